"""examples/quickstart.py and examples/quickstart.ipynb run, and give `exowalk simulate`'s numbers."""

import json
import runpy
import sys
from pathlib import Path

import pytest

from exowalk.cli import main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
DURATION = "2.5"  # s: short, the numbers need not converge to be compared


@pytest.fixture(scope="module")
def quickstart(tmp_path_factory):
    """Run the script in this process; return its globals, its printed lines and its folder."""
    import contextlib
    import io

    out = tmp_path_factory.mktemp("qs")
    argv = sys.argv
    sys.argv = ["quickstart.py", "--controller", "arc", "--duration", DURATION, "--seed", "0", "--out", str(out)]
    buf = io.StringIO()
    try:
        with contextlib.redirect_stdout(buf):
            g = runpy.run_path(str(EXAMPLES / "quickstart.py"), run_name="__main__")
    finally:
        sys.argv = argv
    import matplotlib.pyplot as plt

    plt.close("all")
    return g, buf.getvalue().splitlines(), out


def _rmse(metrics: dict) -> dict:
    return {j: (v["mae_deg"], v["rmse_deg"]) for j, v in metrics["joints"].items()}


@pytest.mark.slow
def test_quickstart_equals_exowalk_simulate(quickstart, tmp_path):
    g, lines, out = quickstart
    with pytest.raises(SystemExit) as e:
        main(["simulate", "--controller", "arc", "--duration", DURATION, "--seed", "0", "--no-figures",
              "--out", str(tmp_path)])
    assert e.value.code == 0
    cli = json.loads((tmp_path / "metrics.json").read_text())
    assert _rmse(g["metrics"]) == _rmse(cli)  # same plant, seed and controller: bit for bit
    assert _rmse(json.loads((out / "metrics.json").read_text())) == _rmse(cli)
    assert g["log"].duration == pytest.approx(float(DURATION))
    assert (out / "quickstart.png").stat().st_size > 10_000 and (out / "log.csv").is_file()
    assert sum(line.startswith(("lhp:", "rkp:")) for line in lines) == 2


@pytest.mark.slow
def test_notebook_runs_and_prints_the_scripts_numbers(quickstart, tmp_path, monkeypatch):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    _, lines, _ = quickstart
    nb = nbformat.read(EXAMPLES / "quickstart.ipynb", as_version=4)
    monkeypatch.delenv("MPLBACKEND", raising=False)  # the kernel draws inline, as in Jupyter
    params = [c for c in nb.cells if "parameters" in c.metadata.get("tags", [])]
    assert len(params) == 1
    params[0].source = f'CONTROLLER = "arc"\nDURATION = {DURATION}\nSEED = 0\n'
    nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}}).execute()
    printed = []
    for c in nb.cells:
        for o in c.get("outputs", []):
            assert o.get("output_type") != "error", o
            if o.get("name") == "stdout":
                printed += o["text"].splitlines()
    joint_lines = [x for x in lines if x.split(":")[0] in ("lhp", "lkp", "rhp", "rkp", "rhr", "lhr")]
    assert len(joint_lines) == 6
    for x in joint_lines:
        assert x in printed
    assert any("image/png" in o.get("data", {}) for c in nb.cells for o in c.get("outputs", []))
