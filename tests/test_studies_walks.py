"""Walks as data (``studies/walks.py``) and ``exowalk reproduce``'s list of them
(``studies/reproduce.py``): a walk two sections declare runs once, the key's two rules, the
pool gives the numbers of a serial run, no controller reads the seed of D_d, the scheduler's
choices."""

from __future__ import annotations

import filecmp
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exowalk.config import config_from_dict
from exowalk.studies import walks as W
from exowalk.studies.walks import Request, Walk, plan_walks, run_walks, walk_key

CFG = config_from_dict({})


def _design(cfg, design: str):
    c = cfg.model_copy(deep=True)
    c.control.arc.design = design
    return c


def test_the_key_resolves_the_seed_and_the_duration():
    a = Walk.of(CFG, "pd")
    assert walk_key(a) == walk_key(Walk.of(CFG, "pd", seed=CFG.plant.seed, duration=CFG.gait.duration))
    assert walk_key(a) != walk_key(Walk.of(CFG, "pd", seed=CFG.plant.seed + 1))
    assert walk_key(a) != walk_key(Walk.of(CFG, "pd", duration=1.0))
    assert walk_key(a) != walk_key(Walk.of(CFG, "pd-matched"))
    assert walk_key(a) == walk_key(Walk.of(CFG, "pd", label="another label"))  # the label is no part of it


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), other=st.integers(0, 2**32 - 1), duration=st.floats(0.01, 600.0),
       name=st.sampled_from(W.DESIGN_FREE + ("arc", "arc-rlc")))
def test_keys_are_equal_exactly_when_the_walks_are(seed, other, duration, name):
    """Over random seeds, durations and names: a walk's key is its own, whatever the label; an
    explicit default equals None; another seed or duration is another walk."""
    a = Walk.of(CFG, name, seed, duration)
    assert walk_key(a) == walk_key(Walk.of(CFG, name, seed, duration, label="x"))
    assert (walk_key(a) == walk_key(Walk.of(CFG, name, other, duration))) == (seed == other)
    assert walk_key(a) != walk_key(Walk.of(CFG, name, seed, duration + 1.0))
    if seed == CFG.plant.seed:
        assert walk_key(a) == walk_key(Walk.of(CFG, name, None, duration))


def test_rule_1_the_design_is_read_only_by_the_arc_variants():
    paper, model = _design(CFG, "paper"), _design(CFG, "model")
    for name in W.DESIGN_FREE:
        assert walk_key(Walk.of(paper, name)) == walk_key(Walk.of(model, name)), name
    for name in ("arc", "arc-partial", "rbf"):
        assert walk_key(Walk.of(paper, name)) != walk_key(Walk.of(model, name)), name


def test_rule_2_arc_paper_is_arc_on_the_paper_design():
    paper, model = _design(CFG, "paper"), _design(CFG, "model")
    assert walk_key(Walk.of(model, "arc-paper")) == walk_key(Walk.of(paper, "arc"))
    assert walk_key(Walk.of(model, "arc-paper")) != walk_key(Walk.of(model, "arc"))


def test_two_sections_declaring_the_same_walk_run_it_once(monkeypatch, tmp_path):
    """A fake runner counts the walks run: the comparison's pd and arc are the model design's pd
    and arc-paper (one walk each, both sections' outputs asked of it); each request's metrics
    carry the name it asked for."""
    from exowalk.studies.comparison import comparison_requests

    calls = []

    def fake(walk, outputs):
        calls.append((walk.controller, tuple(outputs)))
        return {"metrics": {"controller": walk.controller, "joints": {}}, "outputs": {o: None for o in outputs}}

    monkeypatch.setitem(W.KINDS, "track", fake)
    paper, model = _design(CFG, "paper"), _design(CFG, "model")
    first = comparison_requests(paper, tmp_path / "a", ("pd", "arc"), 1.0, logs="all")
    second = comparison_requests(model, tmp_path / "b", ("pd", "arc-paper", "arc"), 1.0, logs="none")
    done = run_walks(first + second, workers=0)
    assert sorted(c for c, _ in calls) == ["arc", "arc", "pd"]  # arc (paper) and arc (model); pd once
    assert len(done) == 3 and len(plan_walks(first + second)) == 3
    pd_outputs = next(o for c, o in calls if c == "pd")
    assert ("log", str(tmp_path / "a" / "pd")) in pd_outputs  # the first section's outputs kept
    assert W.result_of(done, second[1].walk)["metrics"]["controller"] == "arc-paper"
    assert W.result_of(done, first[1].walk)["metrics"]["controller"] == "arc"


def test_reproduce_declares_each_walk_once_and_the_fake_runner_runs_each_once(monkeypatch, tmp_path):
    """The whole list of exowalk reproduce (quick): fewer walks run than the sections declare
    (the comparison's pd / arc are the model design's pd / arc-paper), each once."""
    from exowalk.studies import reproduce as rep

    opts = rep.options(CFG, quick=True)
    parts = rep.parts(CFG, tmp_path, opts)
    requests = [r for p in parts for r in p.requests]
    keys = [walk_key(r.walk) for r in requests]
    calls = []

    def fake(walk, outputs):
        calls.append(walk_key(walk))
        return {"metrics": None, "outputs": {}}

    monkeypatch.setitem(W.KINDS, "track", fake)
    monkeypatch.setitem(W.KINDS, "speed_change", fake)
    run_walks(requests, workers=0)
    assert sorted(calls) == sorted(set(keys))  # each distinct walk once
    assert len(set(keys)) == len(keys) - 2
    names = {p.name for p in parts}
    assert {"plan", "the comparison", "the model design", "the floor", "the units experiment"} <= names


WHEN = ("start_unix_s",)  # when a walk ran (the clock's, not the walk's)


def _numbers(m: dict) -> dict:
    return {k: v for k, v in m.items() if k not in WHEN}


def test_the_pool_gives_the_numbers_of_a_serial_run(tmp_path):
    """Two tiny walks, once here and once on two worker processes: the same metrics (every
    float equal) and byte-identical logs."""
    serial = [Request(Walk.of(CFG, n, seed=3, duration=0.25), (("log", str(tmp_path / "s" / n)),))
              for n in ("pd", "arc-noobserver")]
    pooled = [Request(Walk.of(CFG, n, seed=3, duration=0.25), (("log", str(tmp_path / "p" / n)),))
              for n in ("pd", "arc-noobserver")]
    a = run_walks(serial, workers=0)
    b = run_walks(pooled, workers=2)
    for rs, rp in zip(serial, pooled):
        ma, mb = W.result_of(a, rs.walk), W.result_of(b, rp.walk)
        assert ma["status"] == mb["status"] == "ok", (ma.get("error"), mb.get("error"))
        assert json.dumps(_numbers(ma["metrics"]), sort_keys=True) == json.dumps(_numbers(mb["metrics"]),
                                                                                 sort_keys=True)
        name = rs.walk.controller
        assert filecmp.cmp(tmp_path / "s" / name / "log.csv", tmp_path / "p" / name / "log.csv", shallow=False)


@pytest.mark.parametrize("seed", [1, 7, 4294967295])
def test_no_controller_reads_the_seed_of_d_d(seed):
    """controller_config's claim: every controller built on seed 0 and on ``seed`` commands the
    same torques, tick for tick, from the same states (so walks of several seeds may share a
    model design)."""
    from exowalk.control.registry import make_controller, names
    from exowalk.planning import plan_gait
    from exowalk.reference import Reference

    cfg = _design(CFG, "model")
    other = cfg.model_copy(update={"plant": cfg.plant.model_copy(update={"seed": seed})})
    assert W.controller_config(other).model_dump_json() == cfg.model_dump_json()
    traj = plan_gait(cfg).trajectory
    rng = np.random.default_rng(0)
    for name in names():
        a, b = make_controller(name, cfg, traj), make_controller(name, other, traj)
        a.reset()
        b.reset()
        ref = Reference()
        for k in range(40):
            t = k * 1e-3
            traj.sample_into(t, ref)
            q = ref.q + 1e-3 * rng.standard_normal(6)
            dq = ref.dq + 1e-2 * rng.standard_normal(6)
            assert np.array_equal(np.asarray(a.step(t, q, dq, ref)).copy(), np.asarray(b.step(t, q, dq, ref))), name


class _Pool:
    workers = 2


def test_the_scheduler_prefers_figures_then_its_own_caches_then_the_longest():
    s = W.Scheduler(_Pool())
    big = W.Job(None, (), "big", cost=10.0, affinity="x")
    mine = W.Job(None, (), "mine", cost=6.0, affinity="a")
    small_mine = W.Job(None, (), "small", cost=1.0, affinity="a")
    theirs = W.Job(None, (), "theirs", cost=9.0, affinity="b")
    fig = W.Job(None, (), "fig", cost=0.5, first=True)
    s.seen = {1: {"a"}, 2: {"b"}}
    s.ready = [big, mine, small_mine, theirs, fig]
    assert s._pick(1) is fig  # a finished part's figures first
    assert s._pick(1) is mine  # its own cache, at least half the longest
    assert s._pick(1) is big  # its own is too short now: the longest no other worker holds
    assert s._pick(2) is theirs
    assert s._pick(1) is small_mine
