"""The execution layer: plans carried out through a temporal plan graph (`Executor`)."""

from whsumo.execute.executor import (
    LOCKSTEP,
    STRICT,
    ExecutionError,
    Executor,
    SubmitReport,
)

__all__ = ["LOCKSTEP", "STRICT", "ExecutionError", "Executor", "SubmitReport"]
