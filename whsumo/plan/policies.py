"""The controller's swappable policies, one `typing.Protocol` each (the public extension API).

- `Allocator` (`whsumo.plan.allocation`): which free robot takes which task; whsumo's is
  `NearestFreeRobot`, the paper's greedy nearest-free-robot rule.
- `Router` (`whsumo.plan.routing`): sector paths on the heat map; whsumo's is `SectorRouter`
  (A* on w_ij = d_ij (1 + k_h h_j + k_l l_j)).
- `Coordinator` (`whsumo.plan.coordination`): motion coordination per sector; whsumo's is
  `RollingCoordinator` (rolling CA*/CBS), the plan-once baseline `PlanOnceCoordinator`.
- `JointPlanner` (`whsumo.plan.joint`): the field's kind of motion level, every robot's next
  move at once from read-only arrays, in place of routing and coordination (two-way floors);
  whsumo's is `PibtJointPlanner` (lifelong PIBT, `--planner pibt`).

Pass your own to `whsumo.run(scenario, allocator=..., router=..., coordinator=...)` (or
`joint_planner=...`); each
protocol's docstring says what the policy sees and what it must return. docs/policies.md has
a worked example.
"""

from __future__ import annotations

from whsumo.plan.allocation import Allocator, NearestFreeRobot
from whsumo.plan.coordination import ControllerParts, Coordinator, RollingCoordinator
from whsumo.plan.joint import JointFloor, JointPlanner, PibtJointPlanner
from whsumo.plan.plan_once import PlanOnceCoordinator
from whsumo.plan.routing import Router, SectorRouter

__all__ = [
    "Allocator",
    "ControllerParts",
    "Coordinator",
    "JointFloor",
    "JointPlanner",
    "NearestFreeRobot",
    "PibtJointPlanner",
    "PlanOnceCoordinator",
    "RollingCoordinator",
    "Router",
    "SectorRouter",
]
