"""Bad values, tried as a new user would: one value of ``exowalk config show`` changed.

Every numeric value of the effective configuration (for a list, its first value) is set in
turn to -1, 0, 1e9, inf, nan and "abc". ``exowalk plan`` (and, for a ``plant`` or ``control``
value, a 2 s ``exowalk simulate``; ``--plant ground`` for a ``plant.ground`` value, where it
acts) must then either run (exit 0) or refuse it in one line
on stderr (exit 2) -- never a traceback -- and no output file may hold a non-finite number.
A value the config refuses must be named in that line by its dotted path.

The commands run in-process (``exowalk.cli.main``) on a walk shortened to ``gait.duration =
15`` s (the initial step and two repeated cycles: the same planner code, a third of the rows
to write), without figures; the ``slow`` test draws the plan's figures for each accepted
value of a field the plan reads (gait, body, plant).
"""

from __future__ import annotations

import copy
import io
import json
import math
import re
import tomllib
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import tomli_w

from exowalk.cli import main
from exowalk.config import config_from_dict
from exowalk.errors import ExowalkError

VALUES = [-1, 0, 1e9, math.inf, math.nan, "abc"]


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    """Exit status, stdout and stderr of ``exowalk argv`` run in this process."""
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        try:
            main(argv)
            code = 0
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    return code, out.getvalue(), err.getvalue()


def _effective_config() -> dict:
    code, out, err = run_cli(["config", "show"])
    assert code == 0, err
    return tomllib.loads(out)


def _numeric_leaves(d: dict, path: tuple = ()):
    """(dotted path, index into a list or None) of every number in the config."""
    for k, v in d.items():
        p = (*path, k)
        if isinstance(v, dict):
            yield from _numeric_leaves(v, p)
        elif isinstance(v, bool) or isinstance(v, str):
            continue
        elif isinstance(v, (int, float)):
            yield ".".join(p), None
        elif isinstance(v, list) and v:
            idx: tuple = (0,)
            while isinstance(_get(v, idx), list):
                idx = (*idx, 0)
            if isinstance(_get(v, idx), (int, float)) and not isinstance(_get(v, idx), bool):
                yield ".".join(p), idx


def _get(v, idx):
    for i in idx:
        v = v[i]
    return v


def with_value(base: dict, path: str, idx: tuple | None, value) -> dict:
    d = copy.deepcopy(base)
    keys = path.split(".")
    node = d
    for k in keys[:-1]:
        node = node[k]
    if idx is None:
        node[keys[-1]] = value
    else:
        seq = _get(node[keys[-1]], idx[:-1])
        seq[idx[-1]] = value
    return d


BASE = _effective_config()
SHORT = with_value(BASE, "gait.duration", None, 15.0)
LEAVES = list(_numeric_leaves(BASE))
CASES = [
    pytest.param(path, idx, v, id=f"{path}{'' if idx is None else list(idx)}={v}")
    for path, idx in LEAVES
    for v in VALUES
]


def non_finite(folder: Path) -> list[str]:
    """The output files holding a NaN or an infinity (csv cells, json numbers)."""
    bad = []
    for f in sorted(folder.iterdir()):
        if f.suffix == ".csv":
            df = pd.read_csv(f)
            num = df.select_dtypes(include="number").to_numpy(dtype=float)
            obj = df.select_dtypes(exclude="number")
            if not np.isfinite(num).all() or obj.isna().any().any():
                bad.append(f.name)
        elif f.suffix == ".json":
            def reject(c, _f=f):
                raise ValueError(c)
            try:
                json.loads(f.read_text(), parse_constant=reject)
            except ValueError:
                bad.append(f.name)
    return bad


def check_run(argv: list[str], out: Path, path: str, refused_by_config: bool) -> int:
    code, _, err = run_cli(argv)
    assert code in (0, 2), f"exit {code}: {err}"
    lines = err.strip().splitlines()
    if code == 2:
        assert len(lines) == 1, err
        assert lines[0].startswith("exowalk: error: ")
        if refused_by_config:  # the field, or its model with the field named (a cross-field rule)
            parent, _, name = path.rpartition(".")
            assert lines[0].startswith(f"exowalk: error: {path}:") or (
                lines[0].startswith(f"exowalk: error: {parent}: ") and name in lines[0]), lines[0]
    else:
        assert not refused_by_config, f"accepted although the config refuses it: {path}"
        assert not non_finite(out), non_finite(out)
    return code


def _refused(cfg: dict) -> bool:
    try:
        config_from_dict(cfg)
    except ExowalkError:
        return True
    return False


def _sweep_case(tmp_path: Path, path: str, idx, value, figures: bool) -> None:
    cfg = with_value(SHORT, path, idx, value)
    f = tmp_path / "config.toml"
    f.write_text(tomli_w.dumps(cfg))
    refused = _refused(cfg)
    plan_out = tmp_path / "plan"
    fig = "--figures" if figures else "--no-figures"
    check_run(["plan", "--out", str(plan_out), "--config", str(f), fig], plan_out, path, refused)
    if path.split(".")[0] in ("plant", "control") and not figures:
        controller = "arc" if path.startswith("control.arc.") else "pd"
        plant = ["--plant", "ground"] if path.startswith("plant.ground.") else []  # where they act
        sim_out = tmp_path / "sim"
        check_run(["simulate", "--out", str(sim_out), "--config", str(f), "--duration", "2",
                   "--no-figures", "--controller", controller, *plant], sim_out, path, refused)


def test_every_numeric_field_is_walked():
    """The walk reaches each config section and a list's values (a change here is a new field)."""
    paths = {p for p, _ in LEAVES}
    assert {"gait.step.T_S", "body.foot_length", "plant.exo.hip_bracket_mass", "control.arc.Lambda",
            "plant.disturbance.periodic_amplitude", "hardware.safety.q_min"} <= paths
    assert len(LEAVES) > 100


@pytest.mark.parametrize(("path", "idx", "value"), CASES)
def test_bad_value_is_one_line_or_runs(tmp_path, path, idx, value):
    _sweep_case(tmp_path, path, idx, value, figures=False)


@pytest.mark.slow
@pytest.mark.parametrize(("path", "idx", "value"), [
    c for c in CASES
    if c.values[0].split(".")[0] in ("gait", "body", "plant") and not _refused(with_value(SHORT, *c.values))])
def test_accepted_value_plans_with_figures(tmp_path, path, idx, value):
    _sweep_case(tmp_path, path, idx, value, figures=True)


def test_one_line_names_field_and_range():
    """The issue's examples: the one line names the dotted field and its range."""
    for path, value in [("gait.weight_shift", 1e9), ("gait.step.T_S", math.inf), ("gait.initial_step.L_S", math.inf),
                        ("body.foot_length", math.inf), ("plant.exo.hip_bracket_mass", math.inf)]:
        with pytest.raises(ExowalkError) as e:
            config_from_dict(with_value(BASE, path, None, value))
        assert re.match(rf"{re.escape(path)}: must be a (positive |non-negative )?finite number in [\[(]\S+, \S+[\])]",
                        str(e.value)), str(e.value)
