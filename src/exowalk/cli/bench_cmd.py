"""``exowalk bench``: one JSON object of benchmark figures, keys carrying their unit
(:mod:`exowalk.studies.benchmarks`)."""

from __future__ import annotations

import json
from typing import Annotated, Optional

import typer

from exowalk.cli.app import app


@app.command("bench")
def bench(
    quick: Annotated[bool, typer.Option("--quick", help="Fewer repetitions (a smoke run).")] = False,
    only: Annotated[
        Optional[list[str]], typer.Option("--only", help="Run only these areas (repeatable).")
    ] = None,
) -> None:
    """Time the planner, the controller, the closed loop and the real-time loop."""
    from exowalk.studies.benchmarks import areas, run_benchmarks

    for o in only or []:
        if o not in areas():
            raise typer.BadParameter(f"unknown area {o!r}; known: {sorted(areas())}", param_hint="--only")
    typer.echo(json.dumps(run_benchmarks(quick=quick, only=only), indent=2))
