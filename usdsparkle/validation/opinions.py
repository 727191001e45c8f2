"""Which time codes a rule must check, and which layer holds the opinion it found wrong.

Rules check each authored time sample inside the validation time range, plus the default value
when the range includes the default time code and a default is authored. Between samples a
value is held or interpolated linearly, which stays inside every convex range, so the samples
are enough for the per-input ranges.
"""
from __future__ import annotations

from typing import Iterable

from pxr import Sdf, Usd, UsdValidation


def full_time_range() -> UsdValidation.ValidationTimeRange:
    """Every time code plus the default: what `usdsparkle validate` checks."""
    return UsdValidation.ValidationTimeRange()


def has_authored_default(attr: Usd.Attribute) -> bool:
    """True when some layer authors a default value for `attr`."""
    return any(spec.HasDefaultValue() for spec in attr.GetPropertyStack(Usd.TimeCode.Default()))


def authored_times(attrs: Iterable[Usd.Attribute | None],
                   time_range: UsdValidation.ValidationTimeRange) -> list[Usd.TimeCode]:
    """The time codes at which the authored values of `attrs` must be checked.

    Default first (when included and authored), then the union of the attributes' time samples
    inside the range in increasing order. A range of a single time code yields that time code
    for every time-sampled attribute, so `Validate(stage, [Usd.TimeCode(10)])` checks time 10.
    """
    interval = time_range.GetInterval()
    single = (not interval.IsEmpty() and interval.GetMin() == interval.GetMax()
              and interval.IsMinClosed() and interval.IsMaxClosed())
    want_default = False
    samples: set[float] = set()
    for attr in attrs:
        if attr is None or not attr.HasAuthoredValue():
            continue
        if time_range.IncludesTimeCodeDefault() and has_authored_default(attr):
            want_default = True
        if interval.IsEmpty():
            continue
        if single:
            if attr.GetNumTimeSamples() > 0:
                samples.add(interval.GetMin())
        else:
            samples.update(attr.GetTimeSamplesInInterval(interval))
    times = [Usd.TimeCode.Default()] if want_default else []
    return times + [Usd.TimeCode(t) for t in sorted(samples)]


def time_value(time: Usd.TimeCode) -> float | None:
    """A time code as reported: None for the default time code."""
    return None if time.IsDefault() else float(time.GetValue())


def attribute_layer(attr: Usd.Attribute, time: Usd.TimeCode = Usd.TimeCode.Default()) -> str | None:
    """The layer whose opinion gives `attr` its value at `time` (strongest layer with time
    samples or a default), or the strongest layer that declares it when none holds a value."""
    stack = attr.GetPropertyStack(time)
    for spec in stack:
        if not time.IsDefault() and spec.layer.GetNumTimeSamplesForPath(spec.path) > 0:
            return spec.layer.identifier
        if spec.HasDefaultValue():
            return spec.layer.identifier
    return stack[0].layer.identifier if stack else None


def authored_type_name(attr: Usd.Attribute) -> Sdf.ValueTypeName:
    """The value type the strongest layer declares for `attr`. For a schema property the
    composed `attr.GetTypeName()` is the schema's type whatever the layers say."""
    stack = attr.GetPropertyStack(Usd.TimeCode.Default())
    return stack[0].typeName if stack else attr.GetTypeName()


def declaring_layer(attr: Usd.Attribute) -> str | None:
    """The strongest layer that declares `attr` (where its type name comes from)."""
    stack = attr.GetPropertyStack(Usd.TimeCode.Default())
    return stack[0].layer.identifier if stack else None


def api_schema_layer(prim: Usd.Prim, schema_name: str) -> str | None:
    """The strongest layer whose `apiSchemas` list op names `schema_name` on `prim`."""
    for spec in prim.GetPrimStack():
        if not spec.HasInfo("apiSchemas"):
            continue
        op = spec.GetInfo("apiSchemas")
        if schema_name in op.GetAddedOrExplicitItems():
            return spec.layer.identifier
    return None


def prim_layer(prim: Usd.Prim) -> str | None:
    """The strongest layer with an opinion on `prim`."""
    stack = prim.GetPrimStack()
    return stack[0].layer.identifier if stack else None
