"""The `World` protocol: what moves the robots, seen from the loop.

A world turns commands into motion and reports what its robots sense (`Sensed`), nothing
else (the books add what happened to tasks). `observe()` is the fleet at the start of the next
control step: the faults that strike between steps (radio links lost and regained) have
happened, and asking twice changes nothing; its first report is where the robots start (the
one place that says so is the world's builder). `apply(commands)` carries out that step
(motion delays hold some robots; the rest follow their commands, or their last ones when
their link is down) and returns the fleet after it. `safety()` is the world's own count of what
must never happen (conflicts on the lock-step floor; collisions, teleports and emergency
braking in SUMO; planner errors, the commands it refused as illegal on the floor, in both),
`planner_errors()` the first of those refusals described, `describe(robot)` what it can say of
one robot for a report. Worlds:
`LockstepWorld` (the paper's model) and `SumoWorld` (SUMO through the sim layer).
"""

from __future__ import annotations

from typing import Protocol

from whsumo.plan.contract import Commands, Sensed


class World(Protocol):
    """See the module doc."""

    name: str

    def observe(self) -> Sensed: ...

    def apply(self, commands: Commands) -> Sensed: ...

    def safety(self) -> dict[str, int]: ...

    def planner_errors(self) -> list[dict]: ...

    def describe(self, robot: int) -> dict: ...
