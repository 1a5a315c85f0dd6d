"""Common pydantic base: unknown keys are rejected, assignments are validated, and every
number is finite and inside a plausible range before anything is computed from it.

Every numeric field of a :class:`StrictModel` (a float or int, or the floats/ints of a
list, tuple or nested list) is checked, before its own validators run, against the
intersection of

- the bounds the field declares: ``Field(gt=, ge=, lt=, le=)``, a constrained type
  (``PositiveFloat`` is ``> 0``), or, for the values of a list, ``Field(...,
  json_schema_extra=each(ge=0, le=1))``; and
- the default range of its unit, the first ``[unit]`` of its description
  (:data:`UNIT_RANGES`: durations up to an hour, lengths up to 3 m, masses up to 500 kg,
  angles up to one turn, ...); a field without a unit (gains, ratios, counts) is bounded by
  ``|x| <= 1e6``.

NaN and +-inf are never accepted. The error names the field (pydantic's location, which
``exowalk.config`` turns into the dotted path) and the range, e.g.
``gait.step.T_S: must be a finite number in (0, 3600] s (got inf)``.
:func:`field_range` gives the range of a field as that text (for documentation).
"""

from __future__ import annotations

import math
import re
import types
import typing
from dataclasses import dataclass
from typing import Any, ClassVar

import annotated_types as at
from pydantic import BaseModel, ConfigDict, ValidationError, ValidationInfo, field_validator, model_validator
from pydantic.fields import FieldInfo

#: default range (lower, upper) of a field by the unit in its description
UNIT_RANGES: dict[str, tuple[float, float]] = {
    "s": (0.0, 3600.0),  # durations: up to an hour
    "ms": (0.0, 3.6e6),
    "m": (-3.0, 3.0),  # lengths, heights, positions
    "kg": (0.0, 500.0),
    "kg m^2": (0.0, 100.0),
    "deg": (-360.0, 360.0),
    "rad": (-2.0 * math.pi, 2.0 * math.pi),
    "rad/s": (-100.0, 100.0),
    "m/s^2": (-100.0, 100.0),
    "Hz": (0.0, 1e5),
    "1/s": (0.0, 1e5),
    "N m": (-1e4, 1e4),
    "A": (0.0, 1e3),
    "r/min": (0.0, 1e6),
    "bit/s": (0.0, 1e8),
}
#: range of a numeric field whose description names no unit of UNIT_RANGES
DEFAULT_RANGE: tuple[float, float] = (-1e6, 1e6)

_UNIT = re.compile(r"\[([^\]]+)\]")


def each(**bounds: float) -> dict[str, Any]:
    """``json_schema_extra`` for a list field: bounds (gt, ge, lt, le) of each of its values."""
    unknown = set(bounds) - {"gt", "ge", "lt", "le"}
    if unknown:
        raise TypeError(f"each() takes gt, ge, lt, le, not {sorted(unknown)}")
    return {"each": bounds}


@dataclass(frozen=True)
class Range:
    """The closed or open interval a numeric field's values must lie in."""

    lo: float
    hi: float
    lo_open: bool = False
    hi_open: bool = False
    unit: str = ""

    def holds(self, x: float) -> bool:
        if not math.isfinite(x):
            return False
        above = x > self.lo if self.lo_open else x >= self.lo
        below = x < self.hi if self.hi_open else x <= self.hi
        return above and below

    def __str__(self) -> str:
        text = f"{'(' if self.lo_open else '['}{_num(self.lo)}, {_num(self.hi)}{')' if self.hi_open else ']'}"
        return f"{text} {self.unit}" if self.unit else text

    @property
    def sign(self) -> str:
        """"positive " for (0, ...], "non-negative " for [0, ...], else ""."""
        if self.lo == 0.0:
            return "positive " if self.lo_open else "non-negative "
        return ""


def _num(x: float) -> str:
    """``x`` as ``:g`` writes it, or in full where that would round an integer (2**32 - 1)."""
    x = float(x)
    text = f"{x:g}"
    return str(int(x)) if x.is_integer() and float(text) != x else text


def _is_numeric(annotation: Any) -> bool:
    """Whether a field's type holds floats or ints (bool excluded), alone or in containers."""
    if annotation is bool:
        return False
    if annotation in (float, int):
        return True
    origin = typing.get_origin(annotation)
    if origin is typing.Literal:
        return False
    if origin is typing.Annotated:
        return _is_numeric(typing.get_args(annotation)[0])
    if origin in (list, tuple, dict, typing.Union, types.UnionType, set, frozenset):
        args = typing.get_args(annotation)
        if origin is dict:
            args = args[1:]
        return any(_is_numeric(a) for a in args if a is not Ellipsis)
    return False


def _inner_metadata(annotation: Any):
    """Constraints of ``Annotated`` types inside a field's type (``PositiveFloat | None``)."""
    if typing.get_origin(annotation) is typing.Annotated:
        yield from typing.get_args(annotation)[1:]
    for a in typing.get_args(annotation):
        if typing.get_origin(annotation) is not typing.Annotated:
            yield from _inner_metadata(a)


def _declared(info: FieldInfo) -> dict[str, float]:
    """gt/ge/lt/le that the field declares for its value (scalars) or its values (lists)."""
    out: dict[str, float] = {}
    for m in [*_inner_metadata(info.annotation), *info.metadata]:
        for key, kind in (("gt", at.Gt), ("ge", at.Ge), ("lt", at.Lt), ("le", at.Le)):
            if isinstance(m, kind):
                out[key] = float(getattr(m, key))
        if isinstance(m, at.Interval):
            out.update({k: float(v) for k in ("gt", "ge", "lt", "le") if (v := getattr(m, k)) is not None})
    extra = info.json_schema_extra
    bounds = extra.get("each") if isinstance(extra, dict) else None
    if isinstance(bounds, dict):
        out.update({k: float(v) for k, v in bounds.items() if isinstance(v, (int, float))})
    return out


def range_of(info: FieldInfo) -> Range:
    """The range of a numeric field: its declared bounds within the default of its unit."""
    unit = ""
    for u in _UNIT.findall(info.description or ""):
        if u in UNIT_RANGES:
            unit = u
            break
    lo, hi = UNIT_RANGES.get(unit, DEFAULT_RANGE)
    lo_open = hi_open = False
    d = _declared(info)
    if "gt" in d or "ge" in d:
        lo, lo_open = (d["gt"], True) if "gt" in d else (d["ge"], False)
    if "lt" in d or "le" in d:
        hi, hi_open = (d["lt"], True) if "lt" in d else (d["le"], False)
    return Range(lo, hi, lo_open, hi_open, unit)


def _is_integer(annotation: Any) -> bool:
    """Whether every number a field's type holds is an int."""
    if annotation is int:
        return True
    args = [a for a in typing.get_args(annotation) if a is not type(None) and a is not Ellipsis]
    if typing.get_origin(annotation) is typing.Annotated:
        args = args[:1]
    return bool(args) and all(_is_integer(a) for a in args if _is_numeric(a))


#: pydantic errors of a number's type or bounds: reported as the field's range instead
_NUMBER_ERRORS = {
    "float_parsing", "float_type", "int_parsing", "int_type", "int_from_float", "finite_number",
    "greater_than", "greater_than_equal", "less_than", "less_than_equal", "bool_parsing",
}


def _numbers(v: Any):
    """The numbers (not bools) in a value, through lists, tuples and dicts."""
    if isinstance(v, bool):
        return
    if isinstance(v, (int, float)):
        yield v
    elif isinstance(v, (list, tuple)):
        for x in v:
            yield from _numbers(x)
    elif isinstance(v, dict):
        for x in v.values():
            yield from _numbers(x)


def _problem(rng: Range, is_list: bool, integer: bool) -> str:
    kind = f"a {rng.sign}integer" if integer else f"a {rng.sign}finite number"
    return f"{'each value must be' if is_list else 'must be'} {kind} in {rng}"


def _check(v: Any, rng: Range, is_list: bool, integer: bool) -> None:
    if isinstance(v, dict):  # a table of numbers: the error names the key
        for key, x in v.items():
            try:
                _check(x, rng, is_list, integer)
            except ValueError as err:
                raise ValueError(f"{key}: {err}") from None
        return
    for x in _numbers(v):
        try:
            ok = rng.holds(float(x))
        except OverflowError:  # an int too large for a float
            ok = False
        if not ok:
            raise ValueError(_problem(rng, is_list, integer))


def _schema_bounds(node: dict, rng: Range) -> None:
    """Set the range as JSON Schema bounds on every number of a field's schema node."""
    if node.get("type") in ("number", "integer"):
        if "minimum" not in node and "exclusiveMinimum" not in node:
            node["exclusiveMinimum" if rng.lo_open else "minimum"] = rng.lo
        if "maximum" not in node and "exclusiveMaximum" not in node:
            node["exclusiveMaximum" if rng.hi_open else "maximum"] = rng.hi
    for key in ("items", "anyOf", "prefixItems"):
        sub = node.get(key)
        for s in sub if isinstance(sub, list) else [sub]:
            if isinstance(s, dict):
                _schema_bounds(s, rng)


def field_range(model: type[BaseModel], name: str) -> str | None:
    """The range of ``model``'s field ``name`` as text, or None for a non-numeric field."""
    ranges = getattr(model, "_ranges", {})
    return str(ranges[name]) if name in ranges else None


#: per model class, the fields whose default factory configures some keys (``gait.initial_step``),
#: with those keys as plain data: built once per class, not on every validation
_CONFIGURED: dict[type, dict[str, dict[str, Any]]] = {}


def _configured_defaults(cls: type[BaseModel]) -> dict[str, dict[str, Any]]:
    found = _CONFIGURED.get(cls)
    if found is None:
        found = {}
        for name, info in cls.model_fields.items():
            default = info.default_factory() if info.default_factory is not None else None  # type: ignore[call-arg]
            if isinstance(default, BaseModel) and default.model_fields_set:
                found[name] = default.model_dump(include=set(default.model_fields_set))
        _CONFIGURED[cls] = found
    return found


class StrictModel(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_assignment=True, frozen=False)

    #: range of each numeric field, filled when a subclass is defined
    _ranges: ClassVar[dict[str, Range]] = {}
    #: the numeric fields whose numbers are all ints
    _integer: ClassVar[frozenset[str]] = frozenset()

    @classmethod
    def __pydantic_init_subclass__(cls, **kwargs: Any) -> None:
        super().__pydantic_init_subclass__(**kwargs)
        cls._ranges = {
            name: range_of(info) for name, info in cls.model_fields.items() if _is_numeric(info.annotation)
        }
        cls._integer = frozenset(n for n in cls._ranges if _is_integer(cls.model_fields[n].annotation))

    @classmethod
    def __get_pydantic_json_schema__(cls, core_schema: Any, handler: Any) -> Any:
        """The JSON Schema (``exowalk config schema``) carries each numeric field's range."""
        schema = handler(core_schema)
        target = handler.resolve_ref_schema(schema)
        for name, rng in cls._ranges.items():
            prop = target.get("properties", {}).get(name)
            if isinstance(prop, dict):
                _schema_bounds(prop, rng)
        return schema

    @model_validator(mode="before")
    @classmethod
    def _over_configured_defaults(cls, data: Any) -> Any:
        """A table that sets some keys of a field whose default is a configured instance
        (``gait.initial_step``: the paper's 0.65 s half step, not :class:`StepConfig`'s own
        1.3 s) keeps that instance's other keys: ``[gait.initial_step] L_S = 0.2`` changes the
        length alone, as "missing keys take the paper's defaults" says."""
        if not isinstance(data, dict):
            return data
        out = data
        for name, configured in _configured_defaults(cls).items():
            given = data.get(name)
            if not isinstance(given, dict):
                continue
            kept = {k: v for k, v in configured.items() if k not in given}
            if kept:
                out = dict(out) if out is data else out
                out[name] = {**kept, **given}
        return out

    @field_validator("*", mode="wrap")
    @classmethod
    def _finite_in_range(cls, v: Any, handler: Any, info: ValidationInfo) -> Any:
        rng = cls._ranges.get(info.field_name or "")
        if rng is None:
            return handler(v)
        is_list = isinstance(v, (list, tuple, dict))
        integer = info.field_name in cls._integer
        _check(v, rng, is_list, integer)  # the input as given (before pydantic's own constraints) ...
        try:
            out = handler(v)
        except ValidationError as err:  # "abc", 1.5 for an int: the same one line with the range
            if all(e["type"] in _NUMBER_ERRORS for e in err.errors()):
                where = err.errors()[0].get("loc", ())
                key = f"{where[0]}: " if isinstance(v, dict) and where else ""  # a table's key
                raise ValueError(key + _problem(rng, is_list, integer)) from None
            raise
        _check(out, rng, is_list, integer)  # ... and as parsed ("inf" as a string parses to inf)
        return out
