"""``exowalk run --clock virtual``: a whole session of the runtime (start, walk, stop into standing,
hold, fade) on simulated time, with the model-designed ARC on the sim backend."""

import numpy as np
import pandas as pd
import pytest

from exowalk.cli import main
from exowalk.joints import JOINTS


def _run(args):
    with pytest.raises(SystemExit) as e:
        main(["run", "--no-estop-key", *args])
    return e.value.code


@pytest.mark.slow
def test_arc_session_on_a_virtual_clock_walks_and_stops_into_standing(tmp_path):
    assert _run(["--backend", "sim", "--controller", "arc", "--duration", "14", "--clock", "virtual",
                 "--out", str(tmp_path)]) == 0
    d = pd.read_csv(tmp_path / "log.csv")
    assert {"ramp", "gait", "stopping", "standing", "fade"} <= set(d["phase"])
    assert (d["safety"] == "ok").all()
    gait = d[d["phase"] == "gait"]
    e = np.degrees(np.array([gait[f"q_{j}"] - gait[f"qd_{j}"] for j in JOINTS]))
    assert np.sqrt((e ** 2).mean(axis=1)).max() < 2.0  # the model design tracks (PD: 1-5.6 deg)
    stand = d[d["phase"] == "standing"]
    assert np.abs(stand[[f"dq_{j}" for j in JOINTS]].iloc[-1]).max() < 0.05


def test_virtual_clock_is_refused_on_a_bus_backend(tmp_path, capsys):
    assert _run(["--backend", "canopen", "--clock", "virtual", "--duration", "1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--clock" in err[0]
