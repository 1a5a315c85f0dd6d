"""plan.json's peak joint speeds are the trajectory's, and `exowalk plan` warns when the literal
plan asks a joint for more than the drive's speed (5000 r/min / 160 = 3.27 rad/s by default), or
says on stderr how it retimed the plan (gait.enforce_drive_limits, the default)."""

import subprocess
import sys

import numpy as np
import pytest

from exowalk.config import ExowalkConfig
from exowalk.joints import JOINTS
from exowalk.planning import plan_gait


def test_peak_speed_in_meta_is_the_trajectorys():
    p = plan_gait(ExowalkConfig())
    dq = np.abs(p.trajectory.dq)
    for i, j in enumerate(JOINTS):
        r = p.meta["joint_ranges"][j]
        assert r["max_speed_rad_s"] == pytest.approx(dq[:, i].max(), rel=1e-12)
        k = int(round(r["t_max_speed_s"] / p.trajectory.dt))
        assert dq[k, i] == pytest.approx(r["max_speed_rad_s"], rel=1e-12)


@pytest.mark.parametrize("toml, warned, retimed", [
    ("[gait]\nstretch = 2.0\nenforce_drive_limits = false\n", True, False),
    ("[gait]\nstretch = 3.0\nenforce_drive_limits = false\n", False, False),
    ("[gait]\nstretch = 2.0\n", False, True),
])
def test_plan_warns_above_the_drive_speed(tmp_path, toml, warned, retimed):
    cfg = tmp_path / "c.toml"
    cfg.write_text(toml)
    r = subprocess.run([sys.executable, "-m", "exowalk", "plan", "--no-figures", "--no-zmp-check",
                        "--config", str(cfg), "--out", str(tmp_path / "p")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert ("warning: rkp needs" in r.stderr) == warned
    assert ("retimed: gait.initial_step.T_S 0.65 -> " in r.stderr) == retimed
