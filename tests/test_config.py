"""Config: defaults are the paper's, TOML overrides, bad input names the field."""

import subprocess
import sys

import pytest

from exowalk.config import ExowalkConfig, config_from_dict, config_to_toml, load_config
from exowalk.errors import ExowalkError


def test_paper_defaults():
    c = ExowalkConfig()
    assert c.gait.h == 0.73 and c.gait.g == 9.8 and c.gait.dT == 1.3 and c.gait.T_t == 0.26
    assert c.gait.step.T_S == 1.3 and c.gait.step.t_X == pytest.approx(1.3 / 1.4)
    assert c.gait.initial_step.t_Z == pytest.approx(0.65 / 1.5)
    assert c.control.pd.K_cp == [250, 80, 250, 60, 250, 250]


def test_toml_roundtrip(tmp_path):
    c = ExowalkConfig()
    p = tmp_path / "c.toml"
    p.write_text(config_to_toml(c))
    assert load_config(p) == c


def test_a_partial_table_keeps_the_sections_own_defaults(tmp_path):
    """``[gait.initial_step] L_S = 0.2`` changes the length alone: the paper's 0.65 s half step
    stays (not StepConfig's own 1.3 s), and the derived times follow what is set."""
    p = tmp_path / "c.toml"
    p.write_text("[gait.initial_step]\nL_S = 0.2\n")
    s = load_config(p).gait.initial_step
    paper = ExowalkConfig().gait.initial_step
    assert (s.T_S, s.L_S, s.h_f, s.t_X) == (paper.T_S, 0.2, paper.h_f, paper.t_X)
    s = config_from_dict({"gait": {"initial_step": {"T_S": 1.0}}}).gait.initial_step
    assert (s.T_S, s.L_S, s.t_X, s.t_Z) == (1.0, paper.L_S, pytest.approx(1.0 / 1.4), pytest.approx(1.0 / 1.5))
    with pytest.raises(ExowalkError, match="gait.initial_step"):
        config_from_dict({"gait": {"initial_step": {"t_Z": 0.7}}})  # beyond the kept 0.65 s


def test_override(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text("[gait.step]\nT_S = 1.0\n")
    c = load_config(p)
    assert c.gait.step.T_S == 1.0 and c.gait.step.t_X == pytest.approx(1.0 / 1.4)


@pytest.mark.parametrize(
    "data, field",
    [
        ({"gait": {"foo": 1}}, "gait.foo"),
        ({"gait": {"step": {"t_X": 5.0}}}, "gait.step"),
        ({"gait": {"h": -1}}, "gait.h"),
        ({"gait": {"stretch": 0}}, "gait.stretch"),
        ({"control": {"pd": {"K_cp": [1, 2, 3]}}}, "control.pd.K_cp"),
        ({"control": {"pd": {"K_cd": [1, 2, 3, 4, 5, -6]}}}, "control.pd.K_cd"),
    ],
)
def test_bad_values_name_the_field(data, field):
    with pytest.raises(ExowalkError) as e:
        config_from_dict(data)
    assert e.value.field == field


def test_cli_bad_config_one_line_exit_2(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text("[gait]\nh = 'high'\n")
    r = subprocess.run(
        [sys.executable, "-m", "exowalk", "config", "show", "--config", str(p)],
        capture_output=True, text=True,
    )
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "gait.h" in lines[0] and "Traceback" not in r.stderr
