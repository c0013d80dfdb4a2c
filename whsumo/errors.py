"""The one error type users see: bad input, reported as a single line naming file, key and reason.

Everything that rejects user input (scenario files, CLI overrides, layouts that break a criterion)
raises `InputError`; the CLI turns it into one line on stderr and exit code 2. A policy of the
user's own (allocator, router, coordinator) whose answer cannot be carried out at all raises
`PolicyError`, an `InputError` naming the policy, what it returned and what was expected.
`SimError` is the sim layer's (SUMO's) refusal; one line, exit 1.
"""

from __future__ import annotations


class InputError(Exception):
    """Bad user input: `source` is the file (or "--option"), `key` the dotted key, `reason` why."""

    def __init__(self, source: str, key: str, reason: str) -> None:
        self.source = source
        self.key = key
        self.reason = reason
        super().__init__(self.one_line())

    def one_line(self) -> str:
        where = f"{self.source}: {self.key}" if self.key else self.source
        return f"{where}: {self.reason}"


class CriterionError(InputError):
    """A layout that breaks one of the well-formedness or sector criteria (C1, C2, sector_*)."""

    def __init__(self, source: str, criterion: str, reason: str) -> None:
        self.criterion = criterion
        super().__init__(source, criterion, reason)


class PolicyError(InputError):
    """A policy's answer that cannot be carried out at all (None, a wrong type, a robot, task,
    cell or station that does not exist, one task or robot given twice): `policy` is the
    policy object, `method` the call that answered, `answer` what it returned and `expected`
    what it should have. One line: "policy MyAllocator.allocate: returned ...: expected ..."."""

    def __init__(self, policy: object, method: str, answer: str, expected: str) -> None:
        self.policy = type(policy).__name__
        self.method = method
        self.answer = answer
        self.expected = expected
        super().__init__(
            f"policy {self.policy}.{method}", "", f"returned {answer}: expected {expected}"
        )


class SimError(RuntimeError):
    """SUMO refused a command or lost a robot, or the SUMO session was misused (a second start,
    a command to a closed session). Not bad input: the CLI reports it in one line, exit 1."""
