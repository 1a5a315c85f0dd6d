"""`import exowalk`: the public API of __all__, lazy, every name documented; `make docs` builds it."""

import inspect
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import exowalk

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("mujoco", "pinocchio", "numba", "pandas", "matplotlib", "scipy", "pydantic", "typer")


def test_import_is_lazy():
    """`import exowalk` loads none of the heavy libraries; first use of a name does."""
    code = ("import sys, exowalk; print(sorted(m for m in %r if m in sys.modules)); "
            "exowalk.plan_gait; print('mujoco' in sys.modules, 'pydantic' in sys.modules)" % (HEAVY,))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    first, second = out.splitlines()
    assert first == "[]"
    assert second == "False True"  # planning needs pydantic (the config), not the simulator


def test_every_exported_name_resolves():
    assert len(set(exowalk.__all__)) == len(exowalk.__all__)
    for name in exowalk.__all__:
        assert getattr(exowalk, name) is not None, name
        assert name in dir(exowalk)
    with pytest.raises(AttributeError):
        exowalk.no_such_name  # noqa: B018
    assert exowalk.JOINTS == ("lhp", "lkp", "rhp", "rkp", "rhr", "lhr") and exowalk.N_JOINTS == 6
    # the flow of the API: plan -> controller -> simulate, on a short horizon
    assert "arc" in exowalk.controller_names() and "pd" in exowalk.controller_names()


def _section(doc: str, title: str) -> bool:
    return re.search(rf"^\s*{title}\n\s*-{{{len(title)}}}\s*$", doc, re.M) is not None


@pytest.mark.parametrize("name", exowalk.__all__)
def test_numpy_docstring(name):
    """Functions document Parameters and Returns; classes Parameters or Attributes."""
    obj = getattr(exowalk, name)
    if not (inspect.isfunction(obj) or inspect.isclass(obj)):
        return  # constants: documented for pdoc in exowalk/__init__.py (test_pdoc_documents_every_name)
    doc = inspect.getdoc(obj) or ""
    assert len(doc) > 80, f"{name}: no docstring"
    if inspect.isclass(obj):
        assert _section(doc, "Parameters") or _section(doc, "Attributes"), name
        return
    params = [p for p in inspect.signature(obj).parameters if p not in ("self",)]
    if params:
        assert _section(doc, "Parameters"), f"{name}: no Parameters section"
        for p in params:
            assert re.search(rf"^\s*(\w+, )*{p}\b", doc, re.M), f"{name}: parameter {p} undocumented"
    assert _section(doc, "Returns"), f"{name}: no Returns section"


def test_pdoc_documents_every_name():
    pdoc = pytest.importorskip("pdoc.doc")
    mod = pdoc.Module(exowalk)
    for name in exowalk.__all__:
        member = mod.get(name)
        assert member is not None, name
        assert member.docstring.strip(), f"{name} has no docstring in the API reference"


@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
def test_make_docs_builds(tmp_path):
    pytest.importorskip("pdoc")
    out = tmp_path / "api"
    bin_dir = Path(sys.executable).parent
    # -o: do not (re)install the venv from here; BIN: the interpreter running the tests
    r = subprocess.run(["make", "-s", "-o", ".venv/.installed-test", "docs", f"API_OUT={out}", f"BIN={bin_dir}"],
                       cwd=ROOT, capture_output=True, text=True, env={**os.environ, "MPLBACKEND": "Agg"})
    assert r.returncode == 0, r.stderr
    page = (out / "exowalk.html").read_text()
    for name in exowalk.__all__:
        assert f'id="{name}"' in page, name
    for sub in ("planning", "sim", "control", "model", "config"):
        assert (out / "exowalk" / f"{sub}.html").is_file()
