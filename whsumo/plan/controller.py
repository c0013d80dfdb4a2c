"""The paper's controller, assembled from its parts (Liu et al. 2018, sections IV.A and IV.B).

Every control step, `plan(observation) -> Commands` reads like the method:

1. task level (`TaskLevel`): take in the tasks the books released, link losses and
   reconnections (K-step closures, `KStepRedundancy`); the heat map and the abnormal-robot
   map weight the sector graph (`Router`); allocate tasks, greedily, to the nearest free
   robot (`Allocator`), each with a sector route (`SectorRouting`);
2. motion level: the coordinator prepares (jammed robots are routed around the jam); robots at
   an exit-way are granted the next sector's entryway (`EntrywayReservations`); every sector
   plans its robots (`Coordinator`: rolling CA*/CBS, or the plan-once baseline);
3. the plans go out as commands: each robot's planned cells and the entryway it holds.

After the world has carried out the step, `update(outcome)` takes in where the robots got to
and what the books say happened to their tasks (services, deliveries, errands) and returns
the step's `StepStatus`. The controller never reads a world's state, nor the books, nor the
scenario's start cells: the observation (what the robots sensed, the books' task news) is all
it knows of the robots and their tasks.
"""

from __future__ import annotations

from whsumo.config import Scenario
from whsumo.layout.floor import Layout
from whsumo.plan.allocation import Allocator
from whsumo.plan.answers import check_entryway, check_plans
from whsumo.plan.contract import Commands, Observation, StepStatus
from whsumo.plan.coordination import ControllerParts, Coordinator, RollingCoordinator
from whsumo.plan.entryways import EntrywayReservations
from whsumo.plan.plan_once import PlanOnceCoordinator
from whsumo.plan.routing import Router, SectorRouter, SectorRouting
from whsumo.plan.task_level import TaskLevelController
from whsumo.plan.views import ClosuresView, EntrywaysView, FleetView, read_only_array


class HierarchicalController(TaskLevelController):
    """Task level + motion level of the paper, with swappable allocation, sector routing and
    motion coordination policies (the paper's by default, from the scenario's planner keys)."""

    def __init__(
        self,
        scenario: Scenario,
        layout: Layout,
        *,
        allocator: Allocator | None = None,
        router: Router | None = None,
        coordinator: Coordinator | None = None,
        reanchor_plans: bool = False,
        planner_workers: int = 1,
    ) -> None:
        planner = scenario.planner
        super().__init__(scenario, layout, allocator)
        floor, fleet = self.floor, self.fleet
        self.router = (
            router
            if router is not None
            else SectorRouter(floor.sector_graph, planner.kh, planner.kl)
        )
        self.entryways = EntrywayReservations(floor)
        self.routing = SectorRouting(
            floor,
            fleet,
            self.router,
            self.entryways,
            planner.reroute_threshold,
            planner.unjam_steps,
        )
        if coordinator is None:
            coordinator = (
                RollingCoordinator(
                    planner.horizon, reanchor_plans, planner_workers, planner.jam_steps
                )
                if planner.rolling
                else PlanOnceCoordinator(planner.horizon)
            )
        self.coordinator = coordinator
        coordinator.attach(
            ControllerParts(
                floor,
                FleetView(fleet),
                self.routing,
                EntrywaysView(self.entryways),
                ClosuresView(self.task_level.redundancy),
            )
        )
        self.task_level.set_goal = self._set_goal
        self.task_level.link_back = coordinator.link_back

    # -- one control step --------------------------------------------------------------------

    def plan(self, observation: Observation) -> Commands:
        """Task level, then motion level, for the step `observation.step` (module doc)."""
        step = observation.step
        task_level = self.task_level
        task_level.publish(observation)
        task_level.take_link_events(observation)
        heat, lost = task_level.heat_maps()  # the router gets views it cannot write to
        self.router.update(read_only_array(heat), read_only_array(lost))
        task_level.allocate(step)
        self.coordinator.prepare(step)
        closed = task_level.redundancy.closed_cells()
        standing = task_level.standing_cells()  # robots standing in a two-way floor's aisles
        planned_around = closed | standing if standing else closed
        self.entryways.release(self.fleet.pos)
        self.entryways.grant(self.fleet, closed, self._wanted_entryway)
        plans = check_plans(
            self.coordinator,
            self.coordinator.plan(step, planned_around, observation.sensed.blocked_behind),
            self.fleet.n,
            self.floor.layout.n_cells,
        )
        # The controller's own copies: nothing the coordinator keeps can change them later.
        plans = {robot: list(path) for robot, path in plans.items()}
        last_plan = self.fleet.last_plan
        for robot, path in plans.items():
            last_plan[robot] = path
        return self.decided(plans, dict(self.entryways.holding))

    def update(self, outcome: Observation) -> StepStatus:
        """Take in the world after the step: entryways passed, arrivals, services."""
        return self.task_level.update(outcome, release=self.entryways.release)

    def close(self) -> None:
        """Let go of what the parts hold (the sector planning processes, if any)."""
        close = getattr(self.coordinator, "close", None)
        if close is not None:
            close()

    def _wanted_entryway(self, robot: int, cell: int, sector: int) -> int | None:
        """The coordinator's `wanted_entryway`, checked (None or an entryway cell)."""
        entry = self.coordinator.wanted_entryway(robot, cell, sector)
        return check_entryway(self.coordinator, entry, robot, self.floor.exit_of_entry)

    def _set_goal(self, robot: int, goal: int) -> None:
        self.fleet.goal[robot] = goal
        self.routing.reroute(robot)
        self.coordinator.goal_set(robot)
