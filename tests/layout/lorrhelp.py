"""A small League of Robot Runners problem written into a test's folder, as published."""

from __future__ import annotations

import json
from pathlib import Path

# 5 x 6: walls round a 3 x 4 room; E and S are drivable goal cells.
MAP = """type octile
height 5
width 6
map
@@@@@@
@.E..@
@..S.@
@....@
@@@@@@
"""
WIDTH = 6
FREE = [r * WIDTH + c for r in range(1, 4) for c in range(1, 5)]  # 7..10, 13..16, 19..22
DELAYS = {
    "seed": 3,
    "minDelay": 1,
    "maxDelay": 5,
    "eventModel": "bernoulli",
    "pDelay": 0.02,
    "poissonLambda": 2.0,
    "durationModel": "gaussian",
    "gaussMeanRatio": 0.5,
    "gaussStdRatio": 0.35,
}


def problem(tmp_path: Path, **changes) -> Path:
    """A LoRR 2026-style problem in tmp_path (maps/, agents/, tasks/ beside the JSON); keyword
    arguments replace JSON keys (None drops one) or, as agents= / tasks= / map=, file texts."""
    files = {
        "maps/room.map": changes.pop("map", MAP),
        "agents/room_3.agents": changes.pop(
            "agents", "# version for LoRR 2026\n4\n7\n10\n21\n16\n"
        ),
        "tasks/room.tasks": changes.pop(
            "tasks", "# version for LoRR 2026\r\n3\r\n8,15\r\n14\r\n20,9,22\r\n"
        ),
    }
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(exist_ok=True)
        (tmp_path / name).write_text(text, encoding="utf-8", newline="")
    raw = {
        "mapFile": "maps/room.map",
        "agentFile": "agents/room_3.agents",
        "teamSize": 3,
        "taskFile": "tasks/room.tasks",
        "numTasksReveal": 1.5,
        "agentCounter": 10,
        "version": "2026 LoRR",
        "agentSize": 1.0,
        "delayConfig": DELAYS,
    }
    raw.update(changes)
    raw = {k: v for k, v in raw.items() if v is not None}
    path = tmp_path / "room_3.json"
    path.write_text(json.dumps(raw, indent=4), encoding="utf-8")
    return path
