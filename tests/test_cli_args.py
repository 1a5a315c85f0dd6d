"""Every command checks its numeric arguments before it writes anything: a bad one is one line,
exit 2, and no ``--out`` folder (nor a parent of it) is left behind."""

import pytest

from exowalk.cli import main
from exowalk.errors import ExowalkError

D = ["--duration", "0.2"]
SEED_RANGE = "must be a non-negative integer in [0, 4294967295]"

CASES = [
    # (command and arguments before --out, the option the line names, what else it says)
    (["simulate", "--seed", "-1", *D, "--no-figures"], "--seed", SEED_RANGE + " (got -1), as plant.seed"),
    (["simulate", "--seed", "4294967296", *D, "--no-figures"], "--seed", SEED_RANGE),
    (["simulate", "--duration", "0", "--no-figures"], "--duration", "positive"),
    (["simulate", "--duration", "-1", "--no-figures"], "--duration", "positive"),
    (["simulate", "--duration", "nan", "--no-figures"], "--duration", "positive"),
    (["simulate", "--controller", "nope", *D, "--no-figures"], "--controller", "unknown controller"),
    (["compare", "--seed", "-1", *D, "--no-figures"], "--seed", SEED_RANGE),
    (["compare", "--duration", "0", "--no-figures"], "--duration", "positive"),
    (["compare", "--controllers", "pd,nope", *D, "--no-figures"], "--controllers", "unknown controller"),
    (["compare", "--logs", "some", *D, "--no-figures"], "--logs", "all, main or none"),
    (["run", "--duration", "0"], "--duration", "positive"),
    (["run", "--duration", "-1"], "--duration", "positive"),
    (["run", "--backend", "mock", "--clock", "virtual", *D, "--controller", "nope"], "--controller", "unknown"),
    (["plan", "--zmp-every", "0", "--no-figures"], "--zmp-every", "positive"),
    (["plan", "--zmp-every", "-0.01", "--no-zmp-check", "--no-figures"], "--zmp-every", "positive"),
    (["sweep", "--seed", "-1", *D, "--no-figures"], "--param plant.seed=-1", SEED_RANGE),
    (["sweep", "--seed", "0", "--workers", "0", *D], "--workers", ">= 1"),
    (["sweep", "--seed", "0", "--duration", "-1"], "--duration", "positive"),
    (["ground-sweep", "--seed", "-1", *D, "--no-figures"], "--seed", SEED_RANGE),
    (["ground-sweep", "--seeds", "0,-1", *D, "--no-figures"], "--seeds", SEED_RANGE + " (got -1)"),
    (["ground-sweep", "--duration", "-1", "--no-figures"], "--duration", "positive"),
    (["reproduce", "--seed", "-1", *D], "--seed", SEED_RANGE),
    (["reproduce", "--seeds", "1,-2", *D], "--seeds", SEED_RANGE + " (got -2)"),
    (["reproduce", "--duration", "0"], "--duration", "positive"),
    (["reproduce", "--long-walk", "-5", *D], "--long-walk", "(0, 3600]"),
    (["reproduce", "--workers", "-1", *D], "--workers", ">= 0"),
    (["reproduce", "--floor-seeds", "0,x", *D], "--floor-seeds", "whole numbers"),
]


@pytest.fixture
def no_long_runs(monkeypatch):
    """Should a check regress, reproduce and ground-sweep fail at once instead of running for minutes."""
    def reached(path):
        raise AssertionError(f"reached out_dir({path}): the arguments were not checked first")

    monkeypatch.setattr("exowalk.cli.reproduce_cmd.out_dir", reached)
    monkeypatch.setattr("exowalk.cli.ground_cmd.out_dir", reached)


def refused(capsys, args) -> str:
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        main([str(a) for a in args])
    err = capsys.readouterr().err
    assert e.value.code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


@pytest.mark.parametrize("args, option, says", CASES, ids=[" ".join(c[0][:3]) for c in CASES])
def test_a_bad_argument_is_one_line_exit_2_and_no_out_folder(tmp_path, capsys, no_long_runs, args, option, says):
    out = tmp_path / "new" / "out"
    err = refused(capsys, [*args, "--out", out])
    assert err.startswith(f"exowalk: error: {option}: ") and says in err, err
    assert not (tmp_path / "new").exists()


@pytest.mark.parametrize("args, option", [
    (["--fps", "0"], "--fps"), (["--fps", "-2"], "--fps"), (["--speed", "0"], "--speed"),
    (["--size", "8x8"], "--size"), (["--renderer", "povray"], "--renderer"),
])
def test_animate_checks_its_numbers_before_the_out_folder(tmp_path, capsys, args, option):
    out = tmp_path / "new" / "w.gif"
    err = refused(capsys, ["animate", tmp_path, "--out", out, *args])
    assert err.startswith(f"exowalk: error: {option}: ") and not out.parent.exists()


def test_export_to_a_folder_is_refused_and_leaves_nothing(tmp_path, capsys):
    (tmp_path / "log").mkdir()
    err = refused(capsys, ["export", tmp_path / "log", "--out", tmp_path])
    assert err.startswith("exowalk: error: --out: ") and "is a folder" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log"]  # no .part file


def test_a_refusal_after_the_folder_removes_only_the_empty_folders_it_created(tmp_path, capsys, monkeypatch):
    """A late refusal (here an unreachable step, raised by a stubbed comparison) removes the
    --out folders the command created and left empty; a folder that was there is kept, and so
    is one with a file in it."""
    def unreachable(cfg, folder, *a, **k):
        (folder / "sub").mkdir()  # an empty subfolder goes with it
        raise ExowalkError("gait.step.L_S", "the step is out of the legs' reach")

    monkeypatch.setattr("exowalk.cli.compare_cmd.run_comparison", unreachable)
    there = tmp_path / "there"
    there.mkdir()
    err = refused(capsys, ["compare", "--out", there / "a" / "b", *D])
    assert err.startswith("exowalk: error: gait.step.L_S: ")
    assert there.is_dir() and list(there.iterdir()) == []

    def wrote_then_refused(cfg, folder, *a, **k):
        (folder / "comparison.csv").write_text("joint\n")
        raise ExowalkError("gait.step.L_S", "the step is out of the legs' reach")

    monkeypatch.setattr("exowalk.cli.compare_cmd.run_comparison", wrote_then_refused)
    refused(capsys, ["compare", "--out", there / "c", *D])
    assert (there / "c" / "comparison.csv").exists()
