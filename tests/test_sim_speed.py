"""What makes ``exowalk simulate`` fast changes nothing it writes (issue 11).

- The disk cache of the run's preparation (``exowalk.sim.prepare``): a hit gives the arrays a
  computation gives, and the same log.csv byte for byte; a change of the configuration, of the
  code or of the seed is a miss; a damaged entry is recomputed; ``off`` writes nothing.
- The loop's signal block (one copy per tick of the array the ARC's signals are views of)
  logs the values that copying the entries one by one logs.
- Figs. 7-9 drawn on one reused figure have the pixels of a fresh figure each.
"""

from __future__ import annotations

import hashlib
import pickle

import numpy as np
import pytest

from exowalk.analysis.metrics import of_log
from exowalk.cli import main
from exowalk.config import ExowalkConfig, config_from_dict
from exowalk.control.registry import make_controller
from exowalk.sim import prepare
from exowalk.sim.loop import signal_block, simulate

CFG = ExowalkConfig()


@pytest.fixture(scope="module")
def traj():
    from exowalk.planning import plan_gait

    return plan_gait(CFG).trajectory


@pytest.fixture
def cache(tmp_path, monkeypatch):
    d = tmp_path / "cache"
    monkeypatch.setenv("EXOWALK_CACHE_DIR", str(d))
    return d


def _run(out, *extra) -> bytes:
    with pytest.raises(SystemExit) as e:
        main(["simulate", "--controller", "arc", "--duration", "0.4", "--no-figures", *extra, "--out", str(out)])
    assert e.value.code == 0
    return (out / "log.csv").read_bytes()


def _entries(d):
    return {p.name: p.stat().st_mtime_ns for p in d.glob("*.pkl")}


def test_cached_run_writes_the_log_of_an_uncached_one(tmp_path, cache, monkeypatch):
    first = _run(tmp_path / "a")  # miss: computes and stores trajectory, controller, D_d
    stored = _entries(cache)
    assert sorted(n.split("-")[0] for n in stored) == ["controller", "disturbance", "trajectory"]
    second = _run(tmp_path / "b")  # hit
    assert _entries(cache).keys() == stored.keys()
    monkeypatch.setenv("EXOWALK_CACHE_DIR", "off")
    plain = _run(tmp_path / "c")
    assert hashlib.sha256(first).digest() == hashlib.sha256(second).digest() == hashlib.sha256(plain).digest()
    assert _entries(cache).keys() == stored.keys()  # off: nothing written


def test_a_hit_returns_the_arrays_of_the_computation(cache, traj):
    t1, c1 = prepare.prepared_run(CFG, "arc")
    t2, c2 = prepare.prepared_run(CFG, "arc")  # from the disk
    c0 = make_controller("arc", CFG, traj)
    for a, b in ((t1.q, traj.q), (t2.q, traj.q), (t2.ddq, traj.ddq), (t2.t, traj.t)):
        assert np.array_equal(a, b)
    assert (t2.period, t2.periodic_start) == (traj.period, traj.periodic_start)
    assert type(c2) is type(c0) and set(vars(c2)) == set(vars(c0)) and c2.name == c0.name
    for name, value in vars(c0.params).items():  # every parameter array, whatever the layout grows to
        assert np.array_equal(getattr(c2.params, name), value), name
    d1 = prepare.disturbances(CFG, traj.period, 1e-3, 2600, 3)
    d2 = prepare.disturbances(CFG, traj.period, 1e-3, 2600, 3)
    assert all(np.array_equal(a, b) for a, b in zip(d1, d2))


def test_the_key_changes_with_config_code_and_arguments(monkeypatch):
    base = prepare.entry_key("controller", CFG, "arc")
    other_gain = config_from_dict({"control": {"arc": {"model": {"transfer": 0.25}}}})
    other_gait = config_from_dict({"gait": {"stretch": 2.5}})
    keys = {base, prepare.entry_key("controller", other_gain, "arc"),
            prepare.entry_key("controller", other_gait, "arc"), prepare.entry_key("controller", CFG, "pd"),
            prepare.entry_key("trajectory", CFG, "arc")}
    assert len(keys) == 5
    assert prepare.entry_key("controller", CFG, "arc") == base  # deterministic
    monkeypatch.setattr(prepare, "code_fingerprint", lambda: "edited")
    assert prepare.entry_key("controller", CFG, "arc") != base


def test_the_fingerprint_reads_the_source(tmp_path, monkeypatch):
    """An edit of any exowalk source file is a new fingerprint (checked on a copy of the package)."""
    import shutil

    src = prepare.Path(prepare.__file__).resolve().parents[1]
    pkg = tmp_path / "exowalk"
    shutil.copytree(src, pkg, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(prepare, "__file__", str(pkg / "sim" / "prepare.py"))
    prepare.code_fingerprint.cache_clear()
    try:
        a = prepare.code_fingerprint()
        prepare.code_fingerprint.cache_clear()
        f = pkg / "planning" / "dcm.py"
        f.write_text(f.read_text() + "\n# an edit\n")
        b = prepare.code_fingerprint()
    finally:
        prepare.code_fingerprint.cache_clear()
    assert a != b


def test_a_damaged_entry_is_recomputed(cache, traj):
    prepare.prepared_run(CFG, "pd")
    (entry,) = cache.glob("trajectory-*.pkl")
    entry.write_bytes(entry.read_bytes()[:1000])  # truncated
    t, _ = prepare.prepared_run(CFG, "pd")
    assert np.array_equal(t.q, traj.q)
    assert np.array_equal(pickle.loads(entry.read_bytes())["q"], traj.q)  # rewritten whole


def test_what_is_not_cached():
    assert prepare.cacheable(CFG, "arc") and prepare.cacheable(CFG, "pd")
    assert not prepare.cacheable(config_from_dict({"plant": {"condition": "ground"}}))
    assert not prepare.cacheable(CFG, "no-such-controller")


def test_cache_off_values(monkeypatch):
    for v in ("off", "0", "", "OFF"):
        monkeypatch.setenv("EXOWALK_CACHE_DIR", v)
        assert prepare.cache_dir() is None
    monkeypatch.setenv("EXOWALK_CACHE_DIR", "/some/where")
    assert str(prepare.cache_dir()) == "/some/where"


class _FreshDict:
    """The ARC behind a signals() that builds a new dict every call: the entry-by-entry path."""

    def __init__(self, inner):
        self.inner, self.name = inner, inner.name

    def reset(self):
        self.inner.reset()

    def step(self, t, q, dq, ref):
        return self.inner.step(t, q, dq, ref)

    def signals(self):
        return dict(self.inner.signals())


@pytest.mark.parametrize("name", ["arc", "arc-paper"])
def test_signal_block_logs_what_entry_by_entry_logs(traj, name):
    a = make_controller(name, CFG, traj)
    assert signal_block(a, a.signals()) is not None
    assert signal_block(_FreshDict(a), _FreshDict(a).signals()) is None
    fast = simulate(CFG, a, traj, duration=1.5, seed=2)
    slow = simulate(CFG, _FreshDict(make_controller(name, CFG, traj)), traj, duration=1.5, seed=2)
    assert list(fast.signals) == list(slow.signals)
    for k in slow.signals:
        assert np.array_equal(fast.signals[k], slow.signals[k]), k
    assert np.array_equal(fast.q, slow.q) and np.array_equal(fast.tau_cmd, slow.tau_cmd)


def test_reused_tracking_figure_has_the_pixels_of_fresh_ones(tmp_path):
    """tracking_sections draws Figs. 7-9 on one figure; each equals tracking_figure's own figure."""
    from PIL import Image

    from exowalk.analysis.figures_tracking import FIG_PAIRS, TRACKING_COLUMNS, tracking_figure, tracking_sections
    from exowalk.joints import JOINT_LONG_NAMES

    rng = np.random.default_rng(11)
    n = 3000
    data = {"t": np.arange(n) * 1e-3}
    for c in TRACKING_COLUMNS[1:]:  # a different scale per column: each figure rescales its axes
        data[c] = np.cumsum(rng.normal(size=n)) * rng.uniform(1e-3, 1.0)
    metrics = {"controller": "x", "joints": {}, "torque_limit_nm": {}}
    tracking_sections(tmp_path, "x", data=data, metrics=metrics)
    for num, pair in FIG_PAIRS.items():
        a, b = (JOINT_LONG_NAMES[j] for j in pair)
        tracking_figure(data, pair, tmp_path / f"fresh{num}.png", f"Fig. {num} (x): {a} and {b}")
        reused = np.asarray(Image.open(tmp_path / f"fig{num}_x.png"))
        fresh = np.asarray(Image.open(tmp_path / f"fresh{num}.png"))
        assert reused.shape == fresh.shape and np.array_equal(reused, fresh), num


def test_figure_worker_draws_what_this_process_draws(tmp_path, traj):
    """write_outputs with the second process (FigureWorker) and without: the same log bytes and
    the same PNG pixels; the worker reports success (no silent fallback)."""
    from PIL import Image

    from exowalk.analysis.figures_tracking import FigureWorker
    from exowalk.studies.simulation import write_outputs

    log = simulate(CFG, make_controller("pd", CFG, traj), traj, duration=0.6, seed=1)
    m = of_log(log)
    (tmp_path / "w").mkdir()
    worker = FigureWorker()
    try:
        from exowalk.analysis.figures_tracking import TRACKING_COLUMNS
        from exowalk.sim.log import log_columns

        cols = log_columns(log)
        worker.send(tmp_path / "w", "pd", {c: cols[c] for c in TRACKING_COLUMNS}, m)
        assert worker.wait()
    finally:
        worker.close()
    write_outputs(log, tmp_path / "w", "csv", m, None)
    write_outputs(log, tmp_path / "i", "csv", m, "pd")  # figures in this process, log in a thread
    assert (tmp_path / "w" / "log.csv").read_bytes() == (tmp_path / "i" / "log.csv").read_bytes()
    for num in (7, 8, 9, 10):
        a = np.asarray(Image.open(tmp_path / "w" / f"fig{num}_pd.png"))
        b = np.asarray(Image.open(tmp_path / "i" / f"fig{num}_pd.png"))
        assert np.array_equal(a, b), num


def test_figure_worker_closed_before_a_job_leaves_nothing(tmp_path):
    from exowalk.analysis.figures_tracking import FigureWorker

    worker = FigureWorker()
    worker.close()  # as after an error in the loop
    assert worker._proc.returncode is not None


def test_a_failing_figure_worker_says_so(tmp_path):
    from exowalk.analysis.figures_tracking import TRACKING_COLUMNS, FigureWorker

    worker = FigureWorker()
    try:
        data = {c: np.zeros(10) for c in TRACKING_COLUMNS}
        worker.send(tmp_path / "no" / "such" / "folder", "x", data, {"controller": "x", "joints": {}})
        assert not worker.wait()  # the caller draws the figures itself then
    finally:
        worker.close()


def test_cli_simulate_with_the_figure_process(tmp_path):
    """A run of 5 s draws Figs. 7-10 in the second process: all four PNGs are there."""
    with pytest.raises(SystemExit) as e:
        main(["simulate", "--controller", "pd", "--duration", "5", "--out", str(tmp_path)])
    assert e.value.code == 0
    for num in (7, 8, 9, 10):
        assert (tmp_path / f"fig{num}_pd.png").stat().st_size > 10_000
