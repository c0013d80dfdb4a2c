"""Junction connection reservations on a hand-made foe matrix with known answers."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from whsumo.plan.junction_guard import JunctionGuard

# four connections: 0 and 1 cross, 2 merges with 1, 3 conflicts with nothing (a right turn)
FOES = np.zeros((4, 4), dtype=bool)
for a, b in ((0, 1), (1, 2)):
    FOES[a, b] = FOES[b, a] = True


def test_foes_are_serialised_and_compatible_connections_share():
    guard = JunctionGuard({"j": FOES})
    assert guard.request(10, "j", 0)
    assert not guard.request(11, "j", 1)  # crosses 0
    assert guard.request(12, "j", 2)  # 2 and 0 do not conflict
    assert guard.request(13, "j", 3)  # the right turn goes with anyone
    assert guard.holders("j") == {10: 0, 12: 2, 13: 3}
    guard.release(10)
    assert not guard.request(11, "j", 1)  # still merges with 2
    guard.release(12)
    assert guard.request(11, "j", 1)


def test_one_connection_per_robot_and_repeat_requests_keep_it():
    guard = JunctionGuard({"j": FOES, "k": FOES})
    assert guard.request(1, "j", 3)
    assert guard.request(1, "j", 3)
    assert not guard.request(1, "k", 0)  # must release j first
    guard.release(1)
    guard.release(1)  # releasing twice is harmless
    assert guard.request(1, "k", 0)


@settings(max_examples=60, deadline=None, database=None)
@given(
    st.lists(
        st.tuples(st.sampled_from(["ask", "leave"]), st.integers(0, 5), st.integers(0, 3)),
        max_size=40,
    )
)
def test_held_connections_are_never_foes(ops):
    guard = JunctionGuard({"j": FOES})
    for op, robot, link in ops:
        if op == "ask":
            guard.request(robot, "j", link)
        else:
            guard.release(robot)
        held = list(guard.holders("j").values())
        assert not any(FOES[a, b] for a in held for b in held)
