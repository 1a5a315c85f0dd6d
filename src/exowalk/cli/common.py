"""Options and helpers shared by the commands: the options' types, ``--config``, the ``--out``
folder (made once the arguments are good, removed again if a refused command left it empty).
The argument checks are :mod:`exowalk.studies.checks` (a study runs them too)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from exowalk.config import ExowalkConfig, load_config
from exowalk.errors import ExowalkError
from exowalk.studies.checks import check_as, check_duration, check_seed, seed_list, with_plant

__all__ = ["ConfigOpt", "DurationOpt", "OutOpt", "PlantOpt", "SeedOpt", "check_as", "check_duration", "check_seed",
           "forget_created", "get_config", "out_dir", "remove_empty_created", "seed_list", "with_plant"]

ConfigOpt = Annotated[
    Optional[Path],
    typer.Option("--config", help="TOML file overriding the paper's defaults.", show_default=False),
]
OutOpt = Annotated[Path, typer.Option("--out", help="Output folder (created if missing).")]


def get_config(path: Path | None) -> ExowalkConfig:
    return load_config(path)


_created: list[Path] = []  # the topmost folder each out_dir call of this command created


def out_dir(path: Path) -> Path:
    """Create the ``--out`` folder ``path`` (and its missing parents) and return it.

    Call it once the command's arguments are checked. The topmost folder it creates is
    remembered: should the command then be refused (exit 2), :func:`remove_empty_created`
    removes it again if it holds no file.
    """
    top = None
    for p in (path, *path.parents):
        if p.exists():
            break
        top = p
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ExowalkError("--out", f"cannot create {path}: {err.strerror}") from None
    if top is not None:
        _created.append(top)
    return path


def remove_empty_created() -> None:
    """Remove the folders :func:`out_dir` created in this command that hold no file (empty
    subfolders included); a folder with a file in it is kept, whatever wrote it."""
    import os

    while _created:
        top = _created.pop()
        if not top.is_dir():
            continue
        for root, _dirs, _files in os.walk(top, topdown=False):
            try:
                os.rmdir(root)  # only an empty one goes
            except OSError:
                pass


def forget_created() -> None:
    """Forget the folders :func:`out_dir` created (the command is over)."""
    _created.clear()


DurationOpt = Annotated[
    Optional[float],
    typer.Option("--duration", help="Seconds to simulate (default: gait.duration).", show_default=False),
]
SeedOpt = Annotated[
    Optional[int], typer.Option("--seed", help="Seed of D_d (default: plant.seed).", show_default=False)
]


PlantOpt = Annotated[
    Optional[str],
    typer.Option("--plant", help="suspended (the bench test) or ground (on a floor, with crutches); "
                 "default: plant.condition.", show_default=False),
]
