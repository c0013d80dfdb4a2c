"""Junction conflict tables read from the exported net."""

from __future__ import annotations

import numpy as np
import pytest

from whsumo.sim import junction_conflicts

pytestmark = pytest.mark.sumo


def test_four_way_junction_conflicts(tiny):
    conflicts = junction_conflicts(tiny[2] / "tiny.net.xml")
    j5 = conflicts["j5"]
    assert [c.index for c in j5.connections] == list(range(16))
    assert np.array_equal(j5.foes, j5.foes.T)
    rights = [c.index for c in j5.connections if c.direction == "r"]
    assert len(rights) == 4 and j5.compatible(rights)
    assert j5.foes[j5.index("e9", "e7"), j5.index("e33", "e31")]  # crossing straights
    assert j5.foes[j5.index("e9", "e7"), j5.index("e33", "e7")]  # merging onto e7
    assert not j5.foes[j5.index("e33", "e31"), j5.index("e30", "e32")]  # opposite straights
    straight = j5.index("e33", "e31")
    assert {c.index for c in j5.foes_of("e33", "e31")} == set(np.flatnonzero(j5.foes[straight]))
    assert all(c.via.startswith(":j5_") and c.length > 0 for c in j5.connections)
