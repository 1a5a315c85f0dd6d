"""The ``exowalk`` command (typer). Every command has ``--help``.

Errors a user can cause (a bad config, a bad argument, an unreachable step) print one line
``exowalk: error: <field>: <problem>`` and exit with status 2, never a traceback.
Each command lives in its own module of this package and registers itself on ``app``.
"""

from __future__ import annotations

import sys

import typer

from exowalk.errors import ExowalkError

app = typer.Typer(
    name="exowalk",
    help="Plan, simulate and run DCM walking with adaptive repetitive control.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

# Sub-command modules register themselves on ``app`` when imported.
from exowalk.cli import bench_cmd, config_cmd, run_cmd  # noqa: E402,F401
from exowalk.cli import model_cmd, simulate_cmd  # noqa: E402,F401
from exowalk.cli import plan_cmd  # noqa: E402,F401
from exowalk.cli import compare_cmd  # noqa: E402,F401
from exowalk.cli import reproduce_cmd  # noqa: E402,F401
from exowalk.cli import sweep_cmd  # noqa: E402,F401
from exowalk.cli import animate_cmd, export_cmd, view_cmd  # noqa: E402,F401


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
