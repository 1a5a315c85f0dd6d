"""plan.json's peak joint speeds are the trajectory's, and `exowalk plan` warns when the plan
asks a joint for more than the drive's speed (5000 r/min / 160 = 3.27 rad/s by default)."""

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


@pytest.mark.parametrize("stretch, warned", [(2.0, True), (3.0, False)])
def test_plan_warns_above_the_drive_speed(tmp_path, stretch, warned):
    cfg = tmp_path / "c.toml"
    cfg.write_text(f"[gait]\nstretch = {stretch}\n")
    r = subprocess.run([sys.executable, "-m", "exowalk", "plan", "--no-figures", "--no-zmp-check",
                        "--config", str(cfg), "--out", str(tmp_path / "p")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert ("warning: rkp reaches" in r.stderr) == warned
