"""``exowalk tune``: the model design of the ARC for the configured plant (docs/tuning.md).

Plans the gait, builds the controller's model (``control.nominal``: the built-in description
or ``plant.user_model``), derives every gain by the rules of ``control/design.py`` and prints
one row per joint with the stability condition of each rule (:mod:`exowalk.studies.tuning`).
``--out FILE.toml`` writes the effective configuration with every derived gain as an explicit
override of ``[control.arc.model]``, which ``--config`` accepts and which builds the same
controller. Exit status 0 when every condition holds, 3 when one does not (the table says which).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Annotated

import typer

from exowalk.cli.app import app
from exowalk.cli.common import ConfigOpt, get_config
from exowalk.errors import ExowalkError


@app.command()
def tune(
    config: ConfigOpt = None,
    out: Annotated[Path | None, typer.Option("--out", help="Write the tuned configuration (TOML) here.")] = None,
) -> None:
    """Derive the model design of the ARC for the configured plant and print it per joint."""
    from rich.console import Console
    from rich.table import Table

    from exowalk.studies import tuning

    t0 = time.perf_counter()
    cfg = get_config(config)
    bundle = tuning.design(cfg)
    head, rows, failed = tuning.tune_table(bundle)
    table = Table(title=tuning.title(bundle))
    for h in head:
        table.add_column(h, justify="right")
    for r in rows:
        table.add_row(*r)
    Console(width=200).print(table)
    print(tuning.rbf_line(bundle))
    if out is not None:
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(tuning.tuned_toml(cfg, bundle))
        except OSError as err:
            raise ExowalkError("--out", f"cannot write {out}: {err.strerror}") from None
        print(f"wrote {out}")
    print(f"tuned in {time.perf_counter() - t0:.2f} s")
    if failed:
        for f in failed:
            print(f"exowalk tune: {f}", file=sys.stderr)
        raise typer.Exit(3)
