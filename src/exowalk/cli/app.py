"""The ``exowalk`` typer application: each command module registers its command(s) on ``app``.

It lives apart from :mod:`exowalk.cli` (which imports every command module and holds
``main``) so that a command module imports ``app`` without importing the package that
imports it.
"""

from __future__ import annotations

import typer

app = typer.Typer(
    name="exowalk",
    help="Plan, simulate and run DCM walking with adaptive repetitive control.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
