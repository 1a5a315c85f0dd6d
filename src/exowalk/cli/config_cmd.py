"""``exowalk config show`` (the effective configuration as TOML) and ``exowalk config schema``.

``schema`` prints the JSON Schema (draft 2020-12) of the configuration file, generated from the
pydantic models of :mod:`exowalk.config` (``ExowalkConfig.model_json_schema()``): every table
and key with its type, default, description (units in brackets) and the bounds the models
declare; unknown keys are refused (``additionalProperties: false``), as ``load_config`` refuses
them. Editors that validate TOML against a JSON Schema (e.g. Taplo / Even Better TOML) read it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Optional

import typer

from exowalk.cli.app import app
from exowalk.cli.common import ConfigOpt, get_config
from exowalk.config import config_to_toml
from exowalk.errors import ExowalkError

config_app = typer.Typer(help="Inspect the configuration.", no_args_is_help=True)
app.add_typer(config_app, name="config")

SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"


@config_app.command("show")
def show(config: ConfigOpt = None) -> None:
    """Print the effective configuration (defaults + --config) as TOML."""
    typer.echo(config_to_toml(get_config(config)), nl=False)


_BOUNDS = {"gt": "exclusiveMinimum", "ge": "minimum", "lt": "exclusiveMaximum", "le": "maximum"}


def _each_to_items(node):
    """The per-value bounds of a list field (``json_schema_extra=each(...)``) as JSON Schema's
    ``items`` keywords, so that an editor checks them too."""
    if isinstance(node, dict):
        each = node.pop("each", None)
        if isinstance(each, dict) and isinstance(node.get("items"), dict):
            for k, v in each.items():
                if k in _BOUNDS:
                    node["items"][_BOUNDS[k]] = v
        for v in node.values():
            _each_to_items(v)
    elif isinstance(node, list):
        for v in node:
            _each_to_items(v)
    return node


def config_schema() -> dict:
    """The JSON Schema of an exowalk configuration file (draft 2020-12), from the pydantic models.

    Returns
    -------
    dict
        ``ExowalkConfig.model_json_schema()`` with the draft's ``$schema``, a title and the
        per-value bounds of list fields as ``items`` keywords.
    """
    from exowalk.config import ExowalkConfig

    body = _each_to_items(ExowalkConfig.model_json_schema(mode="validation"))
    body.pop("title", None)
    body.pop("description", None)
    return {
        "$schema": SCHEMA_DIALECT,
        "title": "exowalk configuration",
        "description": "A TOML file for `exowalk ... --config FILE`: each table overrides the paper's "
        "defaults; unknown keys are refused; units are in brackets in each description.",
        **body,
    }


@config_app.command("schema")
def schema(
    out: Annotated[Optional[Path], typer.Option("--out", help="Write the schema to FILE instead of stdout.",
                                                show_default=False)] = None,
) -> None:
    """Print the JSON Schema of the configuration file (for editors), generated from the pydantic models."""
    text = json.dumps(config_schema(), indent=2) + "\n"
    if out is None:
        typer.echo(text, nl=False)
        return
    try:
        out.write_text(text)
    except OSError as err:
        raise ExowalkError("--out", f"cannot write {out}: {err.strerror}") from None
    typer.echo(f"wrote {out}")
