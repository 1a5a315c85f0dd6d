"""The sweep grid: --param parsing, broadcasting, the cartesian product, validation errors."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exowalk.config import ExowalkConfig, config_from_dict
from exowalk.errors import ExowalkError
from exowalk.sweep.grid import build_points, config_data, parse_controllers, parse_param, parse_seeds, split_top_level

BASE = ExowalkConfig()


def test_parse_scalars_lists_and_words():
    ax = parse_param("control.pd.K_cp=100, [1,2,3,4,5,6] ,2.5e2")
    assert ax.path == "control.pd.K_cp"
    assert ax.tokens == ("100", "[1,2,3,4,5,6]", "2.5e2")
    assert ax.values == (100, [1, 2, 3, 4, 5, 6], 250.0)
    assert parse_param("a.b=true,none,rk4").values == (True, None, "rk4")
    assert split_top_level("[[1,2],[3]],{'a': 1, 'b': 2},'x,y'") == ["[[1,2],[3]]", "{'a': 1, 'b': 2}", "'x,y'"]


def test_scalar_broadcasts_to_six_joints_and_literal_sets_each():
    g = build_points(BASE, [parse_param("control.pd.K_cp=100,[1,2,3,4,5,6]")])
    assert g.points[0].config.control.pd.K_cp == [100.0] * 6
    assert g.points[1].config.control.pd.K_cp == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    # the rest of the config is the base's
    assert g.points[0].config.control.pd.K_cd == BASE.control.pd.K_cd
    assert g.points[0].config.control.arc == BASE.control.arc
    # a scalar for a nested list fills its current shape (6 joints x 3 harmonics)
    g = build_points(BASE, [parse_param("plant.disturbance.periodic_amplitude=0")])
    assert g.points[0].config.plant.disturbance.periodic_amplitude == [[0.0] * 3] * 6
    # an optional per-joint list that is unset (None) also takes a scalar
    g = build_points(BASE, [parse_param("control.arc.torque_limit=30")])
    assert g.points[0].config.control.arc.torque_limit == [30.0] * 6


def test_product_size_order_and_values():
    axes = [parse_param("control.arc.Gamma=0.5,2.2,8"), parse_param("gait.stretch=1,2"), parse_seeds("0,1,2,3")]
    g = build_points(BASE, axes)
    assert len(g.points) == 3 * 2 * 4
    assert [p.index for p in g.points] == list(range(24))
    assert len({p.key for p in g.points}) == 24
    # the last axis varies fastest
    assert [p.params["plant.seed"] for p in g.points[:5]] == ["0", "1", "2", "3", "0"]
    for p in g.points:
        c = p.config
        assert c.control.arc.Gamma == [float(p.params["control.arc.Gamma"])] * 6
        assert c.gait.stretch == float(p.params["gait.stretch"])
        assert c.plant.seed == int(p.params["plant.seed"])
    # no axis at all: one point, the base config
    g0 = build_points(BASE, [])
    assert len(g0.points) == 1 and g0.points[0].config == BASE


def test_derived_defaults_follow_the_swept_value():
    """t_X defaults to T_S/1.4: sweeping T_S re-derives it rather than keeping the base's."""
    g = build_points(BASE, [parse_param("gait.step.T_S=1.0,1.3")])
    assert g.points[0].config.gait.step.t_X == pytest.approx(1.0 / 1.4)
    assert g.points[0].config.gait.initial_step == BASE.gait.initial_step
    assert g.points[1].config == BASE
    assert config_from_dict(config_data(BASE)) == BASE
    # a t_X the user set stays set
    user = config_from_dict({"gait": {"step": {"T_S": 1.3, "L_S": 0.66, "h_f": 0.05, "t_X": 0.9}}})
    g = build_points(user, [parse_param("gait.step.T_S=1.2")])
    assert g.points[0].config.gait.step.t_X == 0.9


@pytest.mark.parametrize("text, field, words", [
    ("control.arc.Gama=1,2", "--param control.arc.Gama", "unknown parameter 'Gama'"),
    ("contrl.pd.K_cp=1", "--param contrl.pd.K_cp", "unknown parameter 'contrl'"),
    ("control.pd.K_cp.x=1", "--param control.pd.K_cp.x", "has no fields"),
    ("control.pd.K_cp=[1,2,3]", "--param control.pd.K_cp=[1,2,3]", "needs 6 values"),
    ("control.pd.K_cp=100,-1", "--param control.pd.K_cp=-1", "positive"),
    ("plant.seed=0,abc", "--param plant.seed=abc", "integer"),
    ("control.arc.Phi=inf", "--param control.arc.Phi=inf", "finite"),
    ("control.arc.s_signal=q", "--param control.arc.s_signal=q", "'time' or 'z'"),
    ("gait.step.t_X=5", "--param gait.step.t_X=5", "gait.step: t_X must lie in"),
    ("plant.user_model.path=x.urdf", "--param plant.user_model.path", "not set"),
    ("gait.stretch=1,1", "--param gait.stretch", "repeated"),
    ("gait.stretch=2,2.0", "--param gait.stretch", "repeated"),
    ("gait.stretch", "--param", "PATH=V1"),
])
def test_errors_name_the_path(text, field, words):
    with pytest.raises(ExowalkError) as e:
        build_points(BASE, [parse_param(text)])
    assert e.value.field == field and words in e.value.problem, str(e.value)
    assert "\n" not in str(e.value)


def test_axis_twice_or_overlapping_is_refused():
    with pytest.raises(ExowalkError, match="swept twice"):
        build_points(BASE, [parse_param("gait.stretch=1"), parse_param("gait.stretch=2")])
    with pytest.raises(ExowalkError, match="overlaps"):
        build_points(BASE, [parse_param("control.pd.K_cp=1"), parse_param("control.pd=none")])


def test_seeds_and_controllers():
    assert parse_seeds("0, 7").values == (0, 7)
    with pytest.raises(ExowalkError, match="integers"):
        parse_seeds("0,1.5")
    assert parse_controllers("pd, arc-rlc") == ("pd", "arc-rlc")
    with pytest.raises(ExowalkError, match="unknown controller 'pdx'"):
        parse_controllers("pd,pdx")
    with pytest.raises(ExowalkError, match="no controller"):
        parse_controllers(" , ")


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(0.01, 1e4, allow_nan=False), min_size=1, max_size=4, unique=True),
       st.lists(st.integers(0, 10**6), min_size=1, max_size=3, unique=True))
def test_any_valid_grid_applies_every_value(gammas, seeds):
    toks = [repr(g) for g in gammas]
    g = build_points(BASE, [parse_param("control.arc.Gamma=" + ",".join(toks)),
                            parse_seeds(",".join(map(str, seeds)))])
    assert len(g.points) == len(gammas) * len(seeds)
    got = {(p.config.control.arc.Gamma[0], p.config.plant.seed) for p in g.points}
    assert got == {(x, s) for x in gammas for s in seeds}
