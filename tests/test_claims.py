"""The claims check reads the files: ZMP margin against a hand-made support polygon."""

import numpy as np
import pandas as pd
import pytest

from exowalk.analysis.claims import zmp_margin

META = {
    "geometry": {"foot_length": 0.2, "foot_width": 0.1},
    "initial_feet": {"left": [0.0, 0.1], "right": [0.0, -0.1]},
    "footsteps": [
        {"side": "left", "t_start": 1.0, "t_end": 2.0, "zmp_x": 0.0, "zmp_y": 0.1,
         "swing_side": "right", "swing_start": 1.2, "swing_end": 1.8, "swing_from_x": 0.0, "swing_to_x": 0.3},
    ],
}


def _plan(points):
    t, x, y = zip(*points)
    return pd.DataFrame({"t": t, "zmp_x": x, "zmp_y": y})


def test_margin_double_support_hull():
    # Before the first step both feet are down: hull spans y in [-0.15, 0.15], x in [-0.1, 0.1].
    assert zmp_margin(_plan([(0.5, 0.0, 0.0)]), META) == pytest.approx(0.1)
    assert zmp_margin(_plan([(0.5, 0.0, 0.14)]), META) == pytest.approx(0.01)


def test_margin_single_support_and_outside():
    # Swing phase: only the left foot (centre (0, 0.1), 0.2 x 0.1) supports.
    assert zmp_margin(_plan([(1.5, 0.0, 0.1)]), META) == pytest.approx(0.05)
    assert zmp_margin(_plan([(1.5, 0.0, 0.0)]), META) == pytest.approx(-0.05)
    # After the swing the right foot is down at x = 0.3: the hull now covers the diagonal.
    assert zmp_margin(_plan([(1.9, 0.15, 0.0)]), META) > 0
    assert np.isfinite(zmp_margin(_plan([(1.5, 0.0, 0.1), (0.2, 0.0, 0.0)]), META))
