"""Arguments checked as the configuration checks them, before a study runs or writes anything.

An option that stands in for a config field (``--seed`` for ``plant.seed``) is validated by
that field's own rules (:func:`check_as`), so the CLI and a config file refuse the same values
with the same words; each refusal is one :class:`~exowalk.errors.ExowalkError` naming the
option (the CLI prints it as one line, exit 2).
"""

from __future__ import annotations

from exowalk.errors import ExowalkError

CONDITIONS = ("suspended", "ground")


def check_as(cfg, key: str, value, option: str):
    """``value`` of the option ``option`` checked by the rules of the config field ``key`` that
    it stands in for (``--seed`` for ``plant.seed``), exactly as a config file's value would be.

    Returns the value as the config would hold it; None stays None (the option not given).

    Raises
    ------
    ExowalkError
        Naming ``option``, with the field's range (``--seed: must be a non-negative integer in
        [0, 4294967295] (got -1), as plant.seed``).
    """
    from pydantic import ValidationError

    from exowalk.config import validation_error_to_exowalk

    if value is None:
        return None
    *path, name = key.split(".")
    section = cfg
    for part in path:
        section = getattr(section, part)
    probe = section.model_copy()  # the config's validators, on a copy (validate_assignment)
    try:
        setattr(probe, name, value)
    except ValidationError as err:
        raise ExowalkError(option, f"{validation_error_to_exowalk(err).problem}, as {key}") from None
    return getattr(probe, name)


def seed_list(cfg, text: str, option: str = "--seeds") -> tuple[int, ...]:
    """``--seeds 0,1,2``: each a ``plant.seed`` (the config's range), repeats dropped, at least one."""
    try:
        vals = tuple(dict.fromkeys(int(v) for v in text.split(",") if v.strip()))
    except ValueError:
        raise ExowalkError(option, f"must be comma-separated whole numbers, got {text!r}") from None
    if not vals:
        raise ExowalkError(option, f"must be one or more seeds >= 0, got {text!r}")
    for v in vals:
        check_as(cfg, "plant.seed", v, option)
    return vals


def check_seed(cfg, seed: int | None) -> int | None:
    """A ``--seed`` is a ``plant.seed`` (:func:`check_as`)."""
    return check_as(cfg, "plant.seed", seed, "--seed")


def check_duration(duration: float | None, option: str = "--duration") -> float | None:
    """A duration must be a positive, finite number of seconds (or absent)."""
    if duration is not None and not (0.0 < duration < float("inf")):
        raise ExowalkError(option, f"must be a positive, finite number of seconds, got {duration}")
    return duration


def with_plant(cfg, plant: str | None, option: str = "--plant"):
    """``cfg`` with ``plant.condition`` set to ``plant`` (suspended or ground; unchanged when None)."""
    if plant is None:
        return cfg
    if plant not in CONDITIONS:
        raise ExowalkError(option, f"must be suspended or ground, got {plant!r}")
    return cfg.model_copy(update={"plant": cfg.plant.model_copy(update={"condition": plant})})
