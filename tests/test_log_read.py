"""Reading logs back (:mod:`exowalk.io.logs`): what a crash or a full disk leaves behind.

Every case starts from a real log (``exowalk simulate --duration 0.2``, or ``exowalk run`` on the
mock bus) and is checked through :func:`read_log` and through the CLI (``exowalk export``,
``exowalk animate``): a torn last row is dropped with one warning; anything else broken is one
line, exit 2, no traceback and no output file."""

import warnings

import numpy as np
import pandas as pd
import pytest

from exowalk.cli import main
from exowalk.errors import ExowalkError, ExowalkWarning
from exowalk.io.logs import SENSOR_NAN_BIT, TEXT_COLUMNS, read_log, unmeasured_rows
from exowalk.io.tables import write_csv, write_parquet
from exowalk.joints import JOINTS
from synthetic import synthetic_trajectory


def cli(capsys, *args):
    """Run ``exowalk ARGS``: (exit status, stdout, stderr)."""
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        main([str(a) for a in args])
    out, err = capsys.readouterr()
    return e.value.code, out, err


def refused(capsys, *args) -> str:
    """``exowalk ARGS`` refuses: exit 2, one line on stderr, no traceback; the line."""
    code, _, err = cli(capsys, *args)
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith("exowalk: error: ") and "Traceback" not in err, err
    return err


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    """A real simulate folder (0.2 s: 200 rows) and its log as read from the clean file."""
    d = tmp_path_factory.mktemp("sim")
    with pytest.raises(SystemExit) as e:
        main(["simulate", "--duration", "0.2", "--no-figures", "--out", str(d)])
    assert e.value.code == 0
    return d, (d / "log.csv").read_bytes(), pd.read_csv(d / "log.csv")


def folder_with(tmp_path, sim, data: bytes, name: str = "log.csv"):
    """A copy of the simulate folder whose log is ``data``."""
    d = tmp_path / "run"
    d.mkdir()
    (d / "metrics.json").write_bytes((sim[0] / "metrics.json").read_bytes())
    (d / name).write_bytes(data)
    return d


def edit_field(raw: bytes, line: int, column: str, value: str) -> bytes:
    """``raw`` with the field ``column`` of file line ``line`` (1 = the header) set to ``value``."""
    lines = raw.split(b"\n")
    k = lines[0].decode().split(",").index(column)
    fields = lines[line - 1].split(b",")
    fields[k] = value.encode()
    lines[line - 1] = b",".join(fields)
    return b"\n".join(lines)


def count_states(path) -> int:
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return sum(1 for _, ch, _ in make_reader(f).iter_messages(topics=["/joint_states"]))


# -- a torn last row: dropped, one warning -----------------------------------------------------
@pytest.mark.parametrize("cut", ["mid_row", "no_newline", "short_with_newline"])
def test_a_torn_last_row_is_dropped_with_one_warning(sim, tmp_path, cut):
    d0, raw, clean = sim
    if cut == "mid_row":
        data = raw[:-200]  # cut in the middle of the last row: fewer fields, no newline
    elif cut == "no_newline":
        data = raw[:-1]  # every field there but no newline: its last number may be cut short and still parse
    else:
        last = raw.rfind(b"\n", 0, len(raw) - 1) + 1
        data = raw[: last + 40] + b"\n"
    d = folder_with(tmp_path, sim, data)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        df = read_log(d)
    torn = [w for w in caught if issubclass(w.category, ExowalkWarning)]
    assert len(torn) == 1
    msg = str(torn[0].message)
    assert str(d / "log.csv") in msg and f"line {len(clean) + 1}" in msg and "torn" in msg
    assert len(df) == len(clean) - 1
    np.testing.assert_array_equal(df.to_numpy(float), clean.iloc[:-1].to_numpy(float))


def test_export_of_a_torn_log_has_one_row_fewer_and_says_so_once(sim, tmp_path, capsys):
    d = folder_with(tmp_path, sim, sim[1][:-200])
    out = tmp_path / "walk.mcap"
    code, stdout, err = cli(capsys, "export", d, "--format", "mcap", "--out", out)
    assert code == 0, err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("exowalk: warning: ") and "log.csv: line 201" in lines[0]
    assert count_states(out) == len(sim[2]) - 1 == 199
    assert "/joint_states 199" in stdout


def test_animate_of_a_torn_log_warns_once_and_draws(sim, tmp_path, capsys):
    d = folder_with(tmp_path, sim, sim[1][:-200])
    code, _, err = cli(capsys, "animate", d, "--out", tmp_path / "w.gif", "--fps", 10, "--renderer", "matplotlib",
                       "--size", "64x48")
    assert code == 0, err
    assert err.count("exowalk: warning: ") == 1 and "torn" in err and (tmp_path / "w.gif").exists()


# -- refused: one line naming the file (and line, column), exit 2, nothing written --------------
def header(raw: bytes) -> bytes:
    return raw[: raw.index(b"\n") + 1]


def short_row(raw: bytes, line: int, fields: int) -> bytes:
    """``raw`` with file line ``line`` cut to its first ``fields`` fields (its newline kept)."""
    lines = raw.split(b"\n")
    lines[line - 1] = b",".join(lines[line - 1].split(b",")[:fields])
    return b"\n".join(lines)


def without_column(raw: bytes, k: int) -> bytes:
    return b"\n".join(b",".join(f for i, f in enumerate(ln.split(b",")) if i != k) if ln else ln
                      for ln in raw.split(b"\n"))


CASES = {
    # name: (make the log from the clean bytes, what the line must say)
    "empty": (lambda raw: b"", ["is empty"]),
    "header_only": (header, ["no data rows"]),
    "only_row_torn": (lambda raw: header(raw) + raw.split(b"\n")[1][:30], ["no data rows", "line 2"]),
    "garbage_row": (lambda raw: edit_field(raw, 51, "q_rhp", "0.1x7"), ["line 51", "q_rhp", "not a number"]),
    "nan_in_q": (lambda raw: edit_field(raw, 81, "q_lkp", "nan"), ["line 81", "q_lkp", "finite"]),
    "empty_dq": (lambda raw: edit_field(raw, 12, "dq_rhr", ""), ["line 12", "dq_rhr", "finite"]),
    "inf_tau": (lambda raw: edit_field(raw, 30, "tau_lhp", "inf"), ["line 30", "tau_lhp", "finite"]),
    "nan_t": (lambda raw: edit_field(raw, 5, "t", "nan"), ["line 5", "column t", "finite"]),
    "short_row_inside": (lambda raw: short_row(raw, 61, 20), ["line 61", "20 fields"]),
    "missing_column": (lambda raw: without_column(raw, 7), ["line 1", "dq_lhp"]),  # column 7: dq_lhp
    "missing_t": (lambda raw: without_column(raw, 0), ["line 1", "no column t"]),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_broken_log_is_refused_by_read_log(sim, tmp_path, case):
    make, says = CASES[case]
    d = folder_with(tmp_path, sim, make(sim[1]))
    with pytest.raises(ExowalkError) as e:
        read_log(d)
    for s in [str(d / "log.csv"), *says]:
        assert s in str(e.value), (s, str(e.value))


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_broken_log_is_one_line_exit_2_and_no_export_file(sim, tmp_path, capsys, case):
    make, says = CASES[case]
    d = folder_with(tmp_path, sim, make(sim[1]))
    out = tmp_path / "x" / "walk.mcap"
    err = refused(capsys, "export", d, "--format", "mcap", "--out", out)
    assert all(s in err for s in [str(d / "log.csv"), *says]), err
    assert not out.exists() and not out.with_name("walk.mcap.part").exists() and not out.parent.exists()
    bag = tmp_path / "bag"
    refused(capsys, "export", d, "--format", "rosbag2", "--out", bag)
    assert not bag.exists()


@pytest.mark.parametrize("case", ["empty", "header_only", "nan_in_q"])
def test_animate_refuses_a_broken_log_in_one_line(sim, tmp_path, capsys, case):
    d = folder_with(tmp_path, sim, CASES[case][0](sim[1]))
    out = tmp_path / "a" / "w.gif"
    err = refused(capsys, "animate", d, "--out", out, "--renderer", "matplotlib")
    assert str(d / "log.csv") in err and not out.parent.exists()


def test_nan_is_fine_in_the_columns_that_hold_it_by_design(sim, tmp_path):
    """The ground plant's columns are NaN in flight, tau_cmd may be NaN: passed on as read."""
    clean = sim[2]
    cols = {c: clean[c].to_numpy(float) for c in clean}
    flight = np.zeros(len(clean), dtype=bool)
    flight[50:80] = True
    for c in ("cop_x", "cop_y", "grf_l_z"):
        cols[c] = np.where(flight, np.nan, 0.01)
    cols["tau_cmd_lhp"] = np.where(flight, np.nan, cols["tau_cmd_lhp"])
    d = tmp_path / "ground"
    d.mkdir()
    write_csv(cols, d / "log.csv")
    df = read_log(d)
    assert len(df) == len(clean) and (df["cop_x"].isna().to_numpy() == flight).all()
    assert not unmeasured_rows(df).any()


# -- Parquet ------------------------------------------------------------------------------------
def parquet_folder(tmp_path, sim, cols=None, data: bytes | None = None):
    d = tmp_path / "pq"
    d.mkdir()
    (d / "metrics.json").write_bytes((sim[0] / "metrics.json").read_bytes())  # its start: the stamps
    if data is not None:
        (d / "log.parquet").write_bytes(data)
    else:
        write_parquet(cols, d / "log.parquet")
    return d


def test_parquet_log_reads_and_exports(sim, tmp_path, capsys):
    clean = sim[2]
    d = parquet_folder(tmp_path, sim, {c: clean[c].to_numpy(float) for c in clean})
    np.testing.assert_array_equal(read_log(d).to_numpy(float), clean.to_numpy(float))
    code, _, err = cli(capsys, "export", d, "--out", tmp_path / "w.mcap")
    assert code == 0 and err == ""


@pytest.mark.parametrize("case", ["cut", "junk", "zero_bytes", "no_rows", "nan_in_dq", "missing_tau"])
def test_a_broken_parquet_log_is_one_line_exit_2(sim, tmp_path, capsys, case):
    clean = sim[2]
    cols = {c: clean[c].to_numpy(float) for c in clean}
    good = tmp_path / "good.parquet"
    write_parquet(cols, good)
    data, says = None, []
    if case == "cut":  # the writer died: no footer
        data, says = good.read_bytes()[: good.stat().st_size // 2], ["not a readable Parquet file"]
    elif case == "junk":
        data, says = b"not parquet\n" * 20, ["not a readable Parquet file"]
    elif case == "zero_bytes":
        data, says = b"", ["is empty"]
    elif case == "no_rows":
        cols, says = {c: v[:0] for c, v in cols.items()}, ["no data rows"]
    elif case == "nan_in_dq":
        cols["dq_rkp"] = cols["dq_rkp"].copy()
        cols["dq_rkp"][10] = np.nan
        says = ["row 11", "dq_rkp"]
    else:
        del cols["tau_lhp"]
        says = ["tau_lhp"]
    d = parquet_folder(tmp_path, sim, cols, data)
    with pytest.raises(ExowalkError) as e:
        read_log(d)
    assert all(s in str(e.value) for s in [str(d / "log.parquet"), *says]), str(e.value)
    out = tmp_path / "w.mcap"
    err = refused(capsys, "export", d, "--out", out)
    assert all(s in err for s in says) and not out.exists()


# -- a run log: the supervisor's record of a sensor that read NaN -------------------------------
@pytest.fixture(scope="module")
def tripped_run(tmp_path_factory):
    """``exowalk run``'s loop on the mock bus (virtual clock) whose joint rkp reads NaN from cycle 300."""
    from exowalk.config import ExowalkConfig
    from exowalk.control.pd import PDController
    from exowalk.hardware.bus import MockBus
    from exowalk.hardware.loop import RealtimeLoop
    from exowalk.hardware.realtime import VirtualClock

    cfg = ExowalkConfig()
    h = cfg.hardware
    h.realtime, h.start_ramp, h.stop_fade, h.hold_time = False, 0.2, 0.1, 0.1
    h.max_consecutive_overruns, h.safety.watchdog_periods = 100000, 100000.0  # no timing trips on a loaded machine
    traj = synthetic_trajectory(5.2)
    bus = MockBus(h.period, q0=traj.q[0] - 0.02, inertia=0.1, damping=2.0)

    def hook(loop, k):
        if k == 300:
            loop.bus.nan_joint = 3

    d = tmp_path_factory.mktemp("run")
    RealtimeLoop(h, bus, PDController(cfg.control.pd), traj, d, duration=1.0, install_signals=False, hook=hook,
                 clock=VirtualClock()).run()
    return d


def test_a_run_log_keeps_the_sensor_nan_the_supervisor_tripped_on(tripped_run):
    df = read_log(tripped_run)
    bad = unmeasured_rows(df)
    assert bad.any() and (df.loc[bad, "cycle"] >= 300).all() and df.loc[bad, "trip"].eq("sensor_nan").all()
    assert ((df.loc[bad, "fired"].to_numpy().astype(int) & SENSOR_NAN_BIT) != 0).all()
    assert np.isnan(df.loc[bad, "q_rkp"]).all() and np.isfinite(df.loc[~bad, [f"q_{j}" for j in JOINTS]]).all().all()


def test_export_leaves_the_unmeasured_rows_out_of_joint_states(tripped_run, tmp_path, capsys):
    n = len(read_log(tripped_run))
    n_bad = int(unmeasured_rows(read_log(tripped_run)).sum())
    out = tmp_path / "run.mcap"
    code, _, err = cli(capsys, "export", tripped_run, "--out", out)
    assert code == 0 and err.count("exowalk: warning: ") == 1 and "SENSOR_NAN" in err, err
    assert count_states(out) == n - n_bad


def test_a_nan_q_the_supervisor_did_not_flag_is_refused(tripped_run, tmp_path):
    raw = (tripped_run / "log.csv").read_bytes()
    d = tmp_path / "r"
    d.mkdir()
    (d / "log.csv").write_bytes(edit_field(raw, 101, "q_lhp", "nan"))  # cycle 99: no trip, fired 0
    with pytest.raises(ExowalkError, match=r"line 101, column q_lhp"):
        read_log(d)


def test_the_run_log_text_columns_are_the_loops_name_columns():
    from exowalk.hardware.loop import LOG_NAMES
    from exowalk.hardware.supervisor import Trip

    assert set(LOG_NAMES) == TEXT_COLUMNS
    assert SENSOR_NAN_BIT == 1 << Trip.SENSOR_NAN


def test_reading_some_columns_keeps_the_rules_for_those(sim, tmp_path):
    d = folder_with(tmp_path, sim, edit_field(sim[1], 40, "tau_rkp", ""))
    assert list(read_log(d, ["t", "q_lhp"]).columns) == ["t", "q_lhp"]  # the broken column is not read
    with pytest.raises(ExowalkError, match=r"line 40, column tau_rkp"):
        read_log(d, ["t", "tau_rkp"])  # a joint's torque, though no q_ column is asked for
    with pytest.raises(ExowalkError, match=r"line 1 \(the header\): no column phi_lhp"):
        read_log(d, ["t", "phi_lhp"])
