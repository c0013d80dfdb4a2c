"""The traffic heat-map and the sector-graph edge weights (paper, IV.A).

h_j = robots in sector j (idle robots parked at robot stations excluded) / capacity_j, with the
capacity proportional to the sector's area (one robot per cell). l_j = abnormal robots in j
(motion-delayed or disconnected) normalised the same way. The weight of the edge i -> j is
w_ij = d_ij * (1 + k_h h_j + k_l l_j). Everything is a numpy array indexed by sector id.
"""

from __future__ import annotations

import numpy as np


def heat_map(robot_sectors: np.ndarray, counted: np.ndarray, capacity: np.ndarray) -> np.ndarray:
    """h_j for every sector: counted robots per sector divided by its capacity.

    `robot_sectors[r]` is robot r's sector, `counted[r]` whether it counts (False for idle robots
    parked at robot stations).
    """
    counts = np.bincount(robot_sectors[counted], minlength=len(capacity))
    return counts / capacity


def abnormal_map(
    robot_sectors: np.ndarray, abnormal: np.ndarray, capacity: np.ndarray
) -> np.ndarray:
    """l_j for every sector: delayed or disconnected robots per sector, normalised by capacity."""
    counts = np.bincount(robot_sectors[abnormal], minlength=len(capacity))
    return counts / capacity


def edge_weights(
    distance: np.ndarray, head: np.ndarray, heat: np.ndarray, lost: np.ndarray, kh: float, kl: float
) -> np.ndarray:
    """w_ij = d_ij (1 + k_h h_j + k_l l_j) for edges given as arrays (distance, head sector j)."""
    return distance * (1.0 + kh * heat[head] + kl * lost[head])
