"""Where robots' bodies go while they cross a junction: which connections exclude each other,
and how far from a stop line a robot must wait while a connection is held.

SUMO's foe matrix says which connections' centre lines cross or merge. A robot is a body,
though (0.8 x 0.6 m on the paper's floor, in 1 m cells): a robot turning round inside a
junction sweeps the cells of a robot going straight beside it, one turning right swings its
rear into the next column, and a robot following another at SUMO's gap through a turn comes
closer than a body length, centre to centre, to the one ahead. The independent collision
monitor (`whsumo.sim.monitor`) counts a contact whenever two centres are nearer than a robot's
length, so that is the rule here too: along each connection the robot's centre is sampled
(SUMO places a body on the chord from its rear to its front, both on the path), from the
front at the stop line to the rear out of the junction, and

- two connections are foes when any two of their samples are nearer than the length; a
  connection is its own foe (one robot on it at a time) when a robot following another on it
  at SUMO's gap comes that near through its turn (on a straight one SUMO's car-following
  keeps them a gap apart);
- a robot on an incoming lane, waiting or following, keeps its front `clearance` metres before
  the stop line while a connection is held (0 where its body never comes near): a robot that
  enters a cell waits until the robot planned through it before is clear of it, as a temporal
  plan graph orders them (Hönig et al., RA-L 2019), measured on bodies rather than on cells.

Junctions of the same shape (most of a floor's) are computed once. Pure numpy over the
connections' shapes; no SUMO here.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

SAMPLE_M = 0.05  # the spacing of the centre samples along a path
GAP_M = 0.05  # SUMO's minimum gap behind a leader (the robots' vType minGap)
MARGIN_M = 0.02  # on top of the body length: the samples are this far apart at most
MAX_CLEARANCE_M = 1.0  # one cell: a robot that must wait farther back stays out of the cell


@dataclass(frozen=True)
class Crossing:
    """One connection's path: the internal lane and the lanes it comes from and goes to."""

    shape: Sequence[tuple[float, float]]
    from_shape: Sequence[tuple[float, float]]
    to_shape: Sequence[tuple[float, float]]
    from_lane: str


@dataclass(frozen=True)
class JunctionBodies:
    """`foes[i, j]`: bodies on connections i and j come nearer than a length; `clearance[i]`:
    incoming lane -> metres a robot there keeps its front before the stop line while i is
    held (lanes that need none are left out; `MAX_CLEARANCE_M` or more: out of the cell)."""

    foes: np.ndarray
    clearance: tuple[dict[str, float], ...]


_cache: dict[tuple, tuple[np.ndarray, tuple[dict[int, float], ...]]] = {}


def junction_bodies(crossings: Sequence[Crossing], length_m: float) -> JunctionBodies:
    """The body-based foes and stop-line clearances of one junction's connections (by link
    index), for robots `length_m` long."""
    reach = length_m + MARGIN_M
    # Junctions of one shape anywhere on the floor share one measurement: the key is the
    # geometry around the junction, relative to it, with incoming lanes in an order of their
    # geometry, not of their names.
    origin = crossings[0].shape[0] if crossings and crossings[0].shape else (0.0, 0.0)
    reach_m = 2 * length_m + MARGIN_M + MAX_CLEARANCE_M  # the lanes' metres the samples use

    def relative(points) -> tuple:
        return tuple((round(x - origin[0], 3), round(y - origin[1], 3)) for x, y in points)

    ends = {c.from_lane: relative(c.from_shape[-1:]) for c in crossings if len(c.from_shape) >= 2}
    lanes = sorted(ends, key=lambda lane: ends[lane])
    key = tuple(
        (
            relative(c.shape),
            relative(_clip(c.from_shape[::-1], reach_m)),
            relative(_clip(c.to_shape, reach_m)),
            lanes.index(c.from_lane) if c.from_lane in ends else -1,
        )
        for c in crossings
    )
    if key not in _cache:
        paths = [_centres(c, length_m) for c in crossings]
        waits = [_waiting_centres(crossings, lane, length_m) for lane in lanes]
        _cache[key] = _measure(crossings, paths, lanes, waits, length_m, reach)
    foes, by_index = _cache[key]
    clearance = tuple({lanes[i]: d for i, d in c.items()} for c in by_index)
    return JunctionBodies(foes.copy(), clearance)


def _clip(points: Sequence[tuple[float, float]], metres: float) -> list[tuple[float, float]]:
    """The points of a polyline up to (and including) the first `metres` from its start."""
    out = list(points[:1])
    along = 0.0
    for (x0, y0), (x1, y1) in zip(points, points[1:], strict=False):
        along += ((x1 - x0) ** 2 + (y1 - y0) ** 2) ** 0.5
        if along >= metres:
            f = 1.0 - (along - metres) / max(((x1 - x0) ** 2 + (y1 - y0) ** 2) ** 0.5, 1e-12)
            out.append((x0 + f * (x1 - x0), y0 + f * (y1 - y0)))
            break
        out.append((x1, y1))
    return out


def _measure(
    crossings: Sequence[Crossing],
    paths: list[tuple[np.ndarray, np.ndarray]],
    lanes: list[str],
    waits: list[tuple[np.ndarray, np.ndarray]],
    length_m: float,
    reach: float,
) -> tuple[np.ndarray, tuple[dict[int, float], ...]]:
    """Foes and clearances (by incoming lane index) of one junction shape."""
    n = len(crossings)
    foes = np.zeros((n, n), dtype=bool)
    for i in range(n):
        centres, fronts = paths[i]
        foes[i, i] = _follows_too_near(centres, fronts, length_m, reach)
        for j in range(i + 1, n):
            foes[i, j] = foes[j, i] = _nearest(centres, paths[j][0]) < reach
    clearance = []
    for i, crossing in enumerate(crossings):
        centres, fronts = paths[i]
        needs: dict[int, float] = {}
        for lane_index, lane in enumerate(lanes):
            waiting, wait_fronts = waits[lane_index]  # a robot with its front at -d
            if lane == crossing.from_lane:
                # the robot behind keeps SUMO's gap to this one's rear as well
                d = _clearance_behind(centres, fronts, waiting, wait_fronts, length_m, reach)
            else:
                d = _clearance(centres, waiting, wait_fronts, reach)
            if d > 0:
                needs[lane_index] = d
        clearance.append(needs)
    return foes, tuple(clearance)


def _follows_too_near(
    centres: np.ndarray, fronts: np.ndarray, length_m: float, reach: float
) -> bool:
    """Whether a robot following another on the same connection, SUMO's gap behind it along
    the path, can come nearer than `reach` to it, centre to centre (through a tight turn)."""
    gaps = np.hypot(*(centres[:, None, :] - centres[None, :, :]).transpose(2, 0, 1))
    behind = fronts[None, :] <= fronts[:, None] - length_m - GAP_M + 1e-9
    return bool((gaps[behind] < reach).any())


def _clearance(
    centres: np.ndarray, waiting: np.ndarray, wait_fronts: np.ndarray, reach: float
) -> float:
    """The least d >= 0 (metres before the stop line) at which a waiting robot's centre is
    at least `reach` from every sample of `centres`."""
    gaps = np.hypot(*(waiting[:, None, :] - centres[None, :, :]).transpose(2, 0, 1))
    return _first_clear(gaps.min(axis=1) >= reach, wait_fronts)


def _clearance_behind(
    centres: np.ndarray,
    fronts: np.ndarray,
    waiting: np.ndarray,
    wait_fronts: np.ndarray,
    length_m: float,
    reach: float,
) -> float:
    """As `_clearance`, for the robot right behind on the same lane: with its front at
    min(-d, rear of the one ahead - GAP_M), wherever the one ahead is."""
    back = fronts - length_m - GAP_M  # the follower's front may be here at most
    # waiting sample w (front d <= 0) against the leader at each of its samples
    front = np.minimum(wait_fronts[:, None], back[None, :])
    # on the straight lane the follower's centre moves back with its front
    place = waiting[:, None, :] + (front - wait_fronts[:, None])[:, :, None] * _unit(waiting)
    gaps = np.hypot(*(place - centres[None, :, :]).transpose(2, 0, 1))
    return _first_clear(gaps.min(axis=1) >= reach, wait_fronts)


def _first_clear(far: np.ndarray, wait_fronts: np.ndarray) -> float:
    """The least clearance whose sample and every one farther back are clear."""
    if far.all():
        return 0.0
    # clear from index i on (the samples go back from the stop line)
    bad = np.flatnonzero(~far)
    last_bad = int(bad.max())
    if last_bad + 1 >= len(far):
        return MAX_CLEARANCE_M
    return float(-wait_fronts[last_bad + 1])


def _unit(waiting: np.ndarray) -> np.ndarray:
    """The direction a waiting robot faces (its centres go back from the stop line)."""
    if len(waiting) < 2:
        return np.array([1.0, 0.0])
    step = waiting[0] - waiting[1]
    return step / max(float(np.hypot(*step)), 1e-9)


def _nearest(a: np.ndarray, b: np.ndarray) -> float:
    """The least distance between a point of `a` and a point of `b` (rows of x, y)."""
    distances, _ = cKDTree(b).query(a)
    return float(np.min(distances))


def _centres(crossing: Crossing, length_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The centre of a robot on `crossing` (midpoint of the chord from its rear to its front,
    both on the path) for fronts from the stop line to the rear out of the junction; and the
    fronts (metres past the stop line)."""
    inner = np.asarray(crossing.shape, dtype=float).reshape(-1, 2)
    before = _tail(np.asarray(crossing.from_shape, dtype=float).reshape(-1, 2), length_m + 0.1)
    after = _head(np.asarray(crossing.to_shape, dtype=float).reshape(-1, 2), 2 * length_m + 0.1)
    path = _join(_join(before, inner), after)
    offset = _length(before)
    inner_m = _length(inner)
    fronts = np.arange(0.0, inner_m + length_m + SAMPLE_M, SAMPLE_M)
    front = _at(path, offset + fronts)
    rear = _at(path, np.maximum(offset + fronts - length_m, 0.0))
    return (front + rear) / 2.0, fronts


def _waiting_centres(
    crossings: Sequence[Crossing], lane: str, length_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """The centres of a robot on incoming `lane` with its front 0, 0.05, ... metres before
    its stop line, up to `MAX_CLEARANCE_M`; and those fronts (negative)."""
    shape = next(c.from_shape for c in crossings if c.from_lane == lane)
    tail = _tail(np.asarray(shape, dtype=float).reshape(-1, 2), MAX_CLEARANCE_M + length_m + 0.1)
    total = _length(tail)
    fronts = -np.arange(0.0, MAX_CLEARANCE_M + SAMPLE_M / 2, SAMPLE_M)
    centres = _at(tail, np.maximum(total + fronts - length_m / 2.0, 0.0))
    return centres, fronts


def _length(points: np.ndarray) -> float:
    return float(np.hypot(*np.diff(points, axis=0).T).sum()) if len(points) > 1 else 0.0


def _at(points: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points at arc lengths `s` along the polyline `points` (clamped to its ends)."""
    if len(points) == 1:
        return np.repeat(points, len(s), axis=0)
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])
    return np.column_stack([np.interp(s, along, points[:, 0]), np.interp(s, along, points[:, 1])])


def _tail(points: np.ndarray, metres: float) -> np.ndarray:
    """The last `metres` of a polyline."""
    total = _length(points)
    if total <= metres:
        return points
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])
    start = total - metres
    keep = points[along > start]
    return np.vstack([_at(points, np.array([start])), keep])


def _head(points: np.ndarray, metres: float) -> np.ndarray:
    """The first `metres` of a polyline."""
    total = _length(points)
    if total <= metres:
        return points
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])
    keep = points[along < metres]
    return np.vstack([keep, _at(points, np.array([metres]))])


def _join(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Polyline `a` then `b` (a point shared at the seam once)."""
    if len(a) == 0:
        return b
    if len(b) == 0:
        return a
    if np.allclose(a[-1], b[0]):
        b = b[1:]
    return np.vstack([a, b])
