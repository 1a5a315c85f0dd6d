"""Options and helpers shared by the commands."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from exowalk.config import ExowalkConfig, load_config
from exowalk.errors import ExowalkError

ConfigOpt = Annotated[
    Optional[Path],
    typer.Option("--config", help="TOML file overriding the paper's defaults.", show_default=False),
]
OutOpt = Annotated[Path, typer.Option("--out", help="Output folder (created if missing).")]


def get_config(path: Path | None) -> ExowalkConfig:
    return load_config(path)


def out_dir(path: Path) -> Path:
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ExowalkError("--out", f"cannot create {path}: {err.strerror}") from None
    return path


DurationOpt = Annotated[
    Optional[float],
    typer.Option("--duration", help="Seconds to simulate (default: gait.duration).", show_default=False),
]
SeedOpt = Annotated[
    Optional[int], typer.Option("--seed", help="Seed of D_d (default: plant.seed).", show_default=False)
]


def check_duration(duration: float | None) -> float | None:
    """A ``--duration`` must be a positive, finite number of seconds (or absent)."""
    if duration is not None and not (0.0 < duration < float("inf")):
        raise ExowalkError("--duration", f"must be a positive, finite number of seconds, got {duration}")
    return duration


PlantOpt = Annotated[
    Optional[str],
    typer.Option("--plant", help="suspended (the bench test) or ground (on a floor, with crutches); "
                 "default: plant.condition.", show_default=False),
]


def with_plant(cfg: ExowalkConfig, plant: str | None) -> ExowalkConfig:
    """``cfg`` with ``plant.condition`` set by ``--plant`` (unchanged when absent)."""
    if plant is None:
        return cfg
    if plant not in ("suspended", "ground"):
        raise ExowalkError("--plant", f"must be suspended or ground, got {plant!r}")
    return cfg.model_copy(update={"plant": cfg.plant.model_copy(update={"condition": plant})})
