"""``exowalk bench`` prints one JSON object holding DESIGN.md's keys (values, not timings, are
checked: finite numbers, or a dict of them for the per-step-count figure)."""

import json
import math
import subprocess
import sys

import pytest

DESIGN_KEYS = ["plan_50s_ms", "plan_steps_ms", "arc_step_us_p50", "arc_step_us_p99",
               "sim_realtime_factor", "sim_vs_bare_mujoco", "loop_lateness_us_p99",
               "loop_lateness_us_p999", "loop_overruns", "tune_s", "arc_model_step_us_p99",
               "sim_ground_realtime_factor", "sim_ground_1ms_realtime_factor"]


@pytest.mark.slow
def test_bench_quick_prints_the_contracted_keys():
    r = subprocess.run([sys.executable, "-m", "exowalk", "bench", "--quick"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    figures = json.loads(r.stdout)
    for key in DESIGN_KEYS:
        assert key in figures, key
    assert set(figures["plan_steps_ms"]) == {"10", "40", "160"}
    for key in DESIGN_KEYS:
        vals = figures[key].values() if isinstance(figures[key], dict) else [figures[key]]
        assert all(isinstance(v, (int, float)) and math.isfinite(v) and v >= 0 for v in vals), key


def test_bench_unknown_area_is_one_line_exit_2():
    r = subprocess.run([sys.executable, "-m", "exowalk", "bench", "--only", "nope"], capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "--only" in r.stderr
