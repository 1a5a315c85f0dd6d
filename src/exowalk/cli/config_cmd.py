"""``exowalk config show``: the effective configuration as TOML."""

from __future__ import annotations

import typer

from exowalk.cli import app
from exowalk.cli.common import ConfigOpt, get_config
from exowalk.config import config_to_toml

config_app = typer.Typer(help="Inspect the configuration.", no_args_is_help=True)
app.add_typer(config_app, name="config")


@config_app.command("show")
def show(config: ConfigOpt = None) -> None:
    """Print the effective configuration (defaults + --config) as TOML."""
    typer.echo(config_to_toml(get_config(config)), nl=False)
