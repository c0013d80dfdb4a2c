"""tripinfo.xml of a SUMO run: one record per leg, in SUMO's tripinfo format.

A leg is a trip (see `whsumo.sim.trips`): from leaving a station to parking at the next. Its
record carries SUMO's tripinfo attributes (depart, arrival, duration, routeLength, waitingTime,
waitingCount, lanes and positions, vType), so SUMO's tools read it as they read a tripinfo
file, plus whsumo's: the robot, the stations left and reached (`from`, `to`) and which leg of
which task it was (`leg`: "pickup" to the task's pickup station, "delivery" to its working
station, "return" to a robot station; `task`: the id of the task the robot was on, empty for a
return). SUMO's own tripinfo cannot give this: robots never arrive in SUMO here.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from whsumo.atomic import write_atomic
from whsumo.layout.floor import Layout
from whsumo.net.ids import vehicle_id

if TYPE_CHECKING:
    from whsumo.plan.tasks import Task
    from whsumo.sim.trips import Trip

LEGS = ("pickup", "delivery", "return")


def leg_of(
    trip: Trip, tasks_by_robot: dict[int, list[Task]], station: int, step: float
) -> tuple[str, str]:
    """(leg, task id or "") of `trip`, which ended at station index `station` at control step
    `step`: judged against the task its robot was assigned last before that step."""
    active = None
    for task in tasks_by_robot.get(trip.robot, []):
        if task.assigned is not None and task.assigned <= step + 1e-9:
            active = task
    if active is not None and station == active.pickup:
        return "pickup", str(active.id)
    if active is not None and station == active.working:
        return "delivery", str(active.id)
    return "return", ""


def write_tripinfo(
    path: Path,
    trips: Sequence[Trip],
    tasks: Sequence[Task],
    layout: Layout,
    control_step_s: float,
    vtype: str = "robot",
) -> int:
    """Write `path` (atomically); returns the number of legs written."""
    index = {s.sumo_id: i for i, s in enumerate(layout.stations)}
    names = [s.name for s in layout.stations]
    by_robot: dict[int, list[Task]] = {}
    for task in sorted(tasks, key=lambda t: (t.assigned is None, t.assigned or 0, t.id)):
        if task.robot is not None:
            by_robot.setdefault(task.robot, []).append(task)
    root = ET.Element("tripinfos")
    counts: dict[int, int] = {}
    for trip in sorted(trips, key=lambda t: (t.depart, t.robot)):
        number = counts[trip.robot] = counts.get(trip.robot, -1) + 1
        done = trip.arrival >= 0
        station = index.get(trip.destination, -1)
        end_step = (trip.arrival if done else trip.depart + trip.duration) / control_step_s
        leg, task_id = leg_of(trip, by_robot, station, end_step) if done else ("", "")
        origin = index.get(trip.origin)
        attributes = {  # in SUMO's order; "from" is no keyword argument
            "id": f"{vehicle_id(trip.robot)}.{number}",
            "depart": f"{trip.depart:.2f}",
            "departLane": trip.depart_lane,
            "departPos": f"{trip.depart_pos:.2f}",
            "arrival": f"{trip.arrival:.2f}",
            "arrivalLane": trip.arrival_lane,
            "arrivalPos": f"{trip.arrival_pos:.2f}",
            "duration": f"{trip.duration:.2f}",
            "routeLength": f"{trip.route_length:.2f}",
            "waitingTime": f"{trip.waiting_time:.2f}",
            "waitingCount": str(trip.waiting_count),
            "vType": vtype,
            "robot": str(trip.robot),
            "task": task_id,
            "leg": leg,
            "from": "" if origin is None else names[origin],
            "to": "" if station < 0 else names[station],
        }
        ET.SubElement(root, "tripinfo", attributes)
    ET.indent(root, space="    ")
    text = '<?xml version="1.0" encoding="UTF-8"?>\n'
    text += "<!-- whsumo: one record per leg (a trip from station to station) -->\n"
    write_atomic(path, text + ET.tostring(root, encoding="unicode") + "\n")
    return len(root)
