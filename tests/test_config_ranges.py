"""The range of every numeric config field (exowalk.config.base): present, sane, holding the
defaults, enforced on construction and assignment, and written into the JSON Schema."""

from __future__ import annotations

import math
import tomllib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exowalk.config import ExowalkConfig, config_from_dict, config_to_toml
from exowalk.config.base import UNIT_RANGES, Range, StrictModel, field_range, range_of
from exowalk.config.gait import StepConfig
from exowalk.errors import ExowalkError


def _models(cls: type[StrictModel], seen: set) -> None:
    """Every StrictModel class reachable from ``cls`` through its fields."""
    import typing

    if cls in seen:
        return
    seen.add(cls)
    for info in cls.model_fields.values():
        stack = [info.annotation]
        while stack:
            a = stack.pop()
            if isinstance(a, type) and issubclass(a, StrictModel):
                _models(a, seen)
            stack.extend(typing.get_args(a))


MODELS: set = set()
_models(ExowalkConfig, MODELS)


def _numbers(v):
    if isinstance(v, bool):
        return
    if isinstance(v, (int, float)):
        yield float(v)
    elif isinstance(v, (list, tuple)):
        for x in v:
            yield from _numbers(x)


@pytest.mark.parametrize("model", sorted(MODELS, key=lambda m: m.__name__), ids=lambda m: m.__name__)
def test_every_numeric_field_has_a_sane_range_holding_its_default(model):
    for name, rng in model._ranges.items():
        assert math.isfinite(rng.lo) and math.isfinite(rng.hi) and rng.lo < rng.hi, (model.__name__, name)
        info = model.model_fields[name]
        if info.default_factory is None and info.default is not None and not info.is_required():
            for x in _numbers(info.default):
                assert rng.holds(x), f"{model.__name__}.{name} = {x} outside {rng}"


def test_defaults_round_trip_through_config_show():
    cfg = ExowalkConfig()
    assert config_from_dict(tomllib.loads(config_to_toml(cfg))) == cfg


def test_unit_decides_the_default_range():
    assert field_range(StepConfig, "T_S") == "(0, 3600] s"  # PositiveFloat, a duration
    assert field_range(StepConfig, "L_S") == "(0, 3] m"
    assert field_range(StepConfig, "h_f") == "(0, 3] m"
    assert field_range(StepConfig, "t_X") == "[0, 3600] s"  # float | None: the unit's own range
    assert UNIT_RANGES["kg"] == (0.0, 500.0)


def test_range_text_keeps_whole_numbers_whole():
    assert str(Range(0, 2**32 - 1, unit="")) == "[0, 4294967295]"
    assert str(Range(0, 1e6, lo_open=True)) == "(0, 1e+06]"
    assert Range(0, 1, lo_open=True).sign == "positive " and Range(0, 1).sign == "non-negative "
    assert Range(-1, 1).sign == ""


@pytest.mark.parametrize("value", [math.inf, -math.inf, math.nan, 1e9, -1.0, "inf", "abc"])
def test_refused_on_construction_and_on_assignment(value):
    with pytest.raises(ExowalkError, match=r"^gait\.h: must be a positive finite number in \(0, 3\] m"):
        config_from_dict({"gait": {"h": value}})
    cfg = ExowalkConfig()
    with pytest.raises(ValueError, match=r"must be a positive finite number in \(0, 3\] m"):
        cfg.gait.h = value
    assert cfg.gait.h == 0.73


@settings(max_examples=60, deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True))
def test_a_float_is_accepted_exactly_when_it_is_in_range(x):
    rng = range_of(StepConfig.model_fields["T_S"])
    try:
        StepConfig(T_S=x)
        accepted = True
    except ValueError:
        accepted = False
    assert rng.holds(x) == (math.isfinite(x) and 0.0 < x <= 3600.0)
    if accepted:  # nothing outside the range gets through ...
        assert rng.holds(x)
    if rng.holds(x) and x >= 1e-300:  # ... and the range is all it asks (t_X = T_S / 1.4 in (0, T_S))
        assert accepted


def test_list_values_are_checked_one_by_one():
    with pytest.raises(ExowalkError, match=r"^control\.pd\.K_cp: each value must be a positive finite number"):
        config_from_dict({"control": {"pd": {"K_cp": [1, 1, 1, 1, 1, math.nan]}}})
    with pytest.raises(ExowalkError, match=r"^plant\.limits\.knee: each value must be a finite number in "
                                           r"\[-360, 360\] deg"):
        config_from_dict({"plant": {"limits": {"knee": [0, 400]}}})


def test_schema_carries_the_ranges():
    schema = ExowalkConfig.model_json_schema()
    step = schema["$defs"]["StepConfig"]["properties"]["T_S"]
    assert step["exclusiveMinimum"] == 0 and step["maximum"] == 3600.0
    kcp = schema["$defs"]["PDConfig"]["properties"]["K_cp"]["items"]
    assert kcp["exclusiveMinimum"] == 0.0 and kcp["maximum"] == 1e6
    knee = schema["$defs"]["LimitsConfig"]["properties"]["knee"]["prefixItems"]
    assert all(k["minimum"] == -360.0 and k["maximum"] == 360.0 for k in knee)
