"""The CLI holds no study: ``exowalk.cli`` imports only ``exowalk.studies``, ``exowalk.config``,
``exowalk.io``, the error types (``exowalk.errors``) and itself (read statically with ``ast``,
lazy imports inside functions included; ``if TYPE_CHECKING:`` blocks left out).

The exception: ``cli/run_cmd.py``, the real-time runtime's command, which imports
``exowalk.hardware`` (and, for it, control and planning); it is the lead's this session. Any
other command module that imports an engine fails here, naming the module and the import.
"""

from __future__ import annotations

import ast
from pathlib import Path

CLI = Path(__file__).resolve().parents[1] / "src" / "exowalk" / "cli"
ALLOWED = ("exowalk.cli", "exowalk.studies", "exowalk.config", "exowalk.io", "exowalk.errors")
EXCEPTIONS = {"run_cmd.py": "the real-time runtime (exowalk.hardware): the lead's this session"}


def exowalk_imports(tree: ast.AST) -> set[str]:
    """The exowalk modules a module imports (absolute; the CLI uses no relative import)."""
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and getattr(node.test, "id", getattr(node.test, "attr", "")) == "TYPE_CHECKING":
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.split(".")[0] == "exowalk")
        elif isinstance(node, ast.ImportFrom):
            assert not node.level, "the CLI imports absolutely"
            if (node.module or "").split(".")[0] == "exowalk":
                found.add(node.module)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return found


def allowed(module: str) -> bool:
    return any(module == a or module.startswith(a + ".") for a in ALLOWED)


def test_the_cli_imports_only_studies_config_io_and_errors():
    bad = {}
    for f in sorted(CLI.glob("*.py")):
        if f.name in EXCEPTIONS:
            continue
        wrong = sorted(m for m in exowalk_imports(ast.parse(f.read_text())) if not allowed(m))
        if wrong:
            bad[f.name] = wrong
    assert not bad, f"cli modules importing engines: {bad}"


def test_the_exception_is_still_one():
    """run_cmd.py does import the runtime (else it should lose its exception)."""
    mods = exowalk_imports(ast.parse((CLI / "run_cmd.py").read_text()))
    assert any(m.startswith("exowalk.hardware") for m in mods)


def test_the_reader_finds_lazy_imports_and_skips_type_checking():
    tree = ast.parse("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import exowalk.sim\n"
                     "def f():\n    from exowalk.planning import plan_gait\nimport exowalk.studies.walks\n")
    assert exowalk_imports(tree) == {"exowalk.planning", "exowalk.studies.walks"}
    assert not allowed("exowalk.planning") and allowed("exowalk.studies.walks") and not allowed("exowalk.iox")


def test_no_study_imports_the_cli():
    """The arrow runs one way: studies below the CLI."""
    studies = CLI.parent / "studies"
    for f in sorted(studies.glob("*.py")):
        mods = exowalk_imports(ast.parse(f.read_text()))
        assert not any(m.startswith("exowalk.cli") for m in mods), f.name
