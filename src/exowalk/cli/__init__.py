"""The ``exowalk`` command (typer). Every command has ``--help``.

Errors a user can cause (a bad config, a bad argument, an unreachable step) print one line
``exowalk: error: <field>: <problem>`` and exit with status 2, never a traceback.
Each command lives in its own module of this package and registers itself on ``app``
(:mod:`exowalk.cli.app`); importing them here, in this order, is what builds the command list
of ``exowalk --help``.
"""

from __future__ import annotations

import sys

import typer

from exowalk.cli.app import app
from exowalk.errors import ExowalkError

# isort: off
from exowalk.cli import bench_cmd, config_cmd, run_cmd, model_cmd, simulate_cmd, plan_cmd  # noqa: F401
from exowalk.cli import compare_cmd, reproduce_cmd, sweep_cmd, animate_cmd, export_cmd, view_cmd  # noqa: F401
from exowalk.cli import tune_cmd, ground_cmd  # noqa: F401
# isort: on

__all__ = ["app", "fail", "main"]


def fail(msg: str) -> "typer.Exit":
    """Print one error line and return the Exit(2) to raise."""
    print(f"exowalk: error: {msg}", file=sys.stderr)
    return typer.Exit(2)


def main(argv: list[str] | None = None) -> None:
    """Entry point: run the app, turning user errors into one line and exit status 2."""
    try:
        rv = app(args=argv, prog_name="exowalk", standalone_mode=False)
    except ExowalkError as err:
        print(f"exowalk: error: {err}", file=sys.stderr)
        sys.exit(2)
    except typer.Exit as err:
        sys.exit(err.exit_code)
    except typer.Abort:
        print("exowalk: aborted", file=sys.stderr)
        sys.exit(130)
    except typer.TyperException as err:  # usage errors: bad option, bad value
        fmt = getattr(err, "format_message", None)
        print(f"exowalk: error: {fmt() if fmt else err}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        print("exowalk: interrupted", file=sys.stderr)
        sys.exit(130)
    sys.exit(rv if isinstance(rv, int) else 0)
