"""Random gait parameters: the planner either refuses them with an ExowalkError naming a
parameter, or returns a finite, periodic plan whose ZMP is mid-foot in single support."""

import numpy as np
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

from exowalk.config import config_from_dict
from exowalk.errors import ExowalkError
from exowalk.planning import plan_gait


@given(
    T_S=st.floats(0.6, 2.0),
    L_S=st.floats(0.1, 1.2),
    h_f=st.floats(0.01, 0.12),
    T_t=st.floats(0.05, 0.8),
    stretch=st.floats(0.5, 3.0),
    h=st.floats(0.5, 1.0),
    dT=st.floats(0.2, 2.0),
)
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_random_gaits_plan_or_refuse(T_S, L_S, h_f, T_t, stretch, h, dT):
    T_S = round(T_S, 2)  # whole ticks per period, so samples t and t + T can be compared
    cfg = config_from_dict({"gait": {
        "h": h, "dT": dT, "T_t": T_t, "stretch": stretch, "dt": 0.002 * stretch,
        "duration": stretch * (1.0 + 0.65 + 12 * T_S),
        "step": {"T_S": T_S, "L_S": L_S, "h_f": h_f},
        "initial_step": {"L_S": L_S / 2}, "enforce_drive_limits": False,
    }})
    try:
        p = plan_gait(cfg)
    except ExowalkError as e:
        assert e.field.startswith("gait.")
        event(f"refused: {e.field}")
        return
    event("planned")
    tr = p.trajectory
    assert np.all(np.isfinite(tr.q)) and np.all(np.isfinite(tr.dq)) and np.all(np.isfinite(tr.ddq))
    n, s = int(round(tr.period / tr.dt)), int(round(tr.periodic_start / tr.dt))
    assert np.abs(tr.q[s + n:] - tr.q[s:-n]).max() < 1e-9
    sup = p.signals["support"]
    zmp = p.xy("zmp")
    foot = np.where((sup > 0)[:, None], p.xy("lankle"), p.xy("rankle"))
    single = sup != 0
    assert np.abs(zmp[single] - foot[single]).max() < 1e-6
    assert np.abs(tr.dq[0]).max() < 1e-9
    # weight shift: the ZMP stays in the hull of the two standing feet
    g = p.meta["geometry"]
    pre = p.signals["t"] < stretch * cfg.gait.weight_shift
    assert np.all(np.abs(zmp[pre, 0]) <= g["foot_length"] / 2 + 1e-9)
    assert np.all(np.abs(zmp[pre, 1]) <= g["hip_spacing"] / 2 + g["foot_width"] / 2 + 1e-9)
    # double support: the ZMP stays in the convex hull of both feet
    fl, fw = g["foot_length"], g["foot_width"]
    corners = np.array([[sx * fl / 2, sy * fw / 2] for sx in (-1, 1) for sy in (-1, 1)])
    la, ra = p.xy("lankle"), p.xy("rankle")
    for i in np.nonzero((sup == 0) & ~pre)[0][::10]:
        hull = ConvexHull(np.vstack([la[i] + corners, ra[i] + corners]))
        assert np.all(hull.equations[:, :2] @ zmp[i] + hull.equations[:, 2] <= 1e-9)
