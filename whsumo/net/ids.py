"""The SUMO ids of floor objects, in one place so every layer names them the same way.

Junction `j<id>` is a SUMO node, link `e<id>` an edge with the single lane `e<id>_0`, robot i the
vehicle `robot<i>`, a station its parkingArea `<kind>_<index:04d>` (`Station.sumo_id`), sector s
the polygon `sector_<s>`.
"""

from __future__ import annotations


def node_id(junction: int) -> str:
    """The SUMO node (and junction) id of layout junction `junction`."""
    return f"j{junction}"


def edge_id(link: int) -> str:
    """The SUMO edge id of layout link `link`."""
    return f"e{link}"


def lane_id(link: int) -> str:
    """The id of the one lane of link `link`'s edge."""
    return f"e{link}_0"


def vehicle_id(robot: int) -> str:
    """The SUMO vehicle id of robot number `robot` (0-based)."""
    return f"robot{robot}"


def sector_poly_id(sector: int) -> str:
    """The id of sector `sector`'s outline polygon."""
    return f"sector_{sector}"
