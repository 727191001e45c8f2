"""Rules on prims with SparkleMaterialAPI: value types, ranges and looks that cannot work.

Every rule is `fn(prim, time_range) -> list[Problem]` and checks each authored time sample of
the inputs it reads (and the authored default), so a bad value keyed at frame 10 is reported
at time 10. Inputs connected to another input (a NodeGraph interface) are read where their
value comes from; inputs driven by a shader output are computed at render time and skipped.
"""
from __future__ import annotations

import math
from typing import Any, Callable

from pxr import Sdf, Usd, UsdShade, UsdValidation

from ..material import has_sparkle
from ..core.params import PARAMETERS, ParamSpec, SPEC_BY_NAME, TAU_DIVISOR, tau_of
from ..core import methods
from ..plugin import SCHEMA_NAME
from ..scene.mtlx_materials import is_output, producing_attribute, usd_value
from .opinions import (api_schema_layer, attribute_layer, authored_times, authored_type_name,
                       declaring_layer, has_authored_default, prim_layer, time_value)
from .problems import ERROR, WARNING, Problem, rule_name

INPUT_RANGE = rule_name("SparkleInputRange")
INPUT_TYPE = rule_name("SparkleInputType")
FLAKES_COVER_EVERYTHING = rule_name("SparkleFlakesCoverEverything")
INVISIBLE = rule_name("SparkleInvisible")
ON_NON_MATERIAL = rule_name("SparkleOnNonMaterial")
UNKNOWN_INPUT = rule_name("SparkleUnknownInput")
METHOD_API = rule_name("SparkleMethodAPI")
UNREAD_INPUT = rule_name("SparkleUnreadMethodInput")

# "Nothing can sparkle": fewer than one sparkling pixel expected in a 4K UHD frame filled with
# the material.
FRAME_PIXELS = 3840 * 2160
# A fade that dims flakes to 1/1000 within 10 cm of the camera hides them at any usable distance.
MIN_FADE_DISTANCE = 0.01  # metres: 2^(-0.1 / 0.01) < 1e-3


_ARTICLE = {"float": "a float", "int": "an int", "color3f": "a color3f", "token": "a token"}


def _input_attribute(prim: Usd.Prim, spec: ParamSpec) -> Usd.Attribute | None:
    attr = prim.GetAttribute(spec.attr_name)
    return attr if attr and attr.IsAuthored() else None


def _value_attribute(attr: Usd.Attribute) -> Usd.Attribute | None:
    """The attribute whose value the input takes (following interface connections), or None
    when a shader output drives it."""
    source = producing_attribute(UsdShade.Input(attr))
    if source is None:
        return attr
    return None if is_output(source) else source


def _fits_kind(spec: ParamSpec, value: Any) -> bool:
    """True when `value` is the kind of value the input holds (text for a token, numbers
    otherwise), so that its range can be checked."""
    if spec.usd_type == "token":
        return isinstance(value, str)
    if spec.usd_type == "color3f":
        return isinstance(value, tuple) and all(isinstance(c, float) for c in value)
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _type_mismatch(attr: Usd.Attribute, spec: ParamSpec) -> bool:
    return authored_type_name(attr).type != Sdf.ValueTypeNames.Find(spec.usd_type).type


class _Inputs:
    """The sparkle inputs of one prim: the authored attributes and their values at a time."""

    def __init__(self, prim: Usd.Prim):
        self.prim = prim
        self.authored: dict[str, Usd.Attribute] = {}
        self.sources: dict[str, Usd.Attribute] = {}
        for spec in PARAMETERS:
            attr = _input_attribute(prim, spec)
            if attr is None:
                continue
            self.authored[spec.name] = attr
            source = _value_attribute(attr)
            if source is not None:
                self.sources[spec.name] = source

    def value(self, name: str, time: Usd.TimeCode) -> Any:
        spec = SPEC_BY_NAME[name]
        source = self.sources.get(name)
        raw = source.Get(time) if source is not None else None
        return spec.default if raw is None else usd_value(raw)

    def valid_values(self, names: tuple[str, ...], time: Usd.TimeCode) -> dict[str, Any] | None:
        """Values of `names` at `time`, or None when one of them is unusable (another rule
        reports it)."""
        values = {}
        for name in names:
            spec = SPEC_BY_NAME[name]
            value = self.value(name, time)
            if not _fits_kind(spec, value) or spec.check(value) is not None:
                return None
            values[name] = value
        return values

    def times(self, names: tuple[str, ...], time_range: UsdValidation.ValidationTimeRange
              ) -> list[Usd.TimeCode]:
        return authored_times([self.sources.get(n) for n in names], time_range)

    def blame(self, names: tuple[str, ...], time: Usd.TimeCode) -> str:
        """The input of `names` to name in a problem at `time`: the first one whose own
        opinion holds at that time (a default, or time samples), else the first authored."""
        authored = [n for n in names if n in self.sources]
        for name in authored:
            source = self.sources[name]
            if time.IsDefault() and has_authored_default(source):
                return name
            if not time.IsDefault() and source.GetNumTimeSamples() > 0:
                return name
        return authored[0] if authored else names[0]

    def layer(self, name: str, time: Usd.TimeCode) -> str | None:
        source = self.sources.get(name) or self.authored.get(name)
        return attribute_layer(source, time) if source is not None else prim_layer(self.prim)


def check_input_types(prim: Usd.Prim, time_range: UsdValidation.ValidationTimeRange
                      ) -> list[Problem]:
    """Each authored sparkle input must be declared with the schema's value type."""
    problems = []
    for spec in PARAMETERS:
        attr = _input_attribute(prim, spec)
        if attr is None:
            continue
        actual = authored_type_name(attr)
        expected = Sdf.ValueTypeNames.Find(spec.usd_type)
        if actual == expected:
            continue
        same_data = actual.type == expected.type
        if same_data:
            message = (f"{spec.attr_name} is declared {actual}, the schema declares {expected}: "
                       f"the values are read correctly but tools that follow the schema treat "
                       f"it as a different kind of value. Fix: declare it as "
                       f"`{expected} {spec.attr_name}`.")
        else:
            message = (f"{spec.attr_name} is declared {actual}, the schema declares {expected}: "
                       f"the renderer expects {_ARTICLE[spec.usd_type]} and converts or "
                       f"refuses the value, and USD tools that follow the schema ignore "
                       f"it. Fix: declare it as `{expected} {spec.attr_name}` (e.g. "
                       f"usdsparkle author --set {spec.name}=...).")
        problems.append(Problem(INPUT_TYPE, WARNING if same_data else ERROR, message,
                                str(prim.GetPath()), spec.attr_name, None, declaring_layer(attr)))
    return problems


def check_input_ranges(prim: Usd.Prim, time_range: UsdValidation.ValidationTimeRange
                       ) -> list[Problem]:
    """Each authored sparkle input value, at each time sample, must be in its valid range."""
    problems = []
    inputs = _Inputs(prim)
    for name, source in inputs.sources.items():
        spec = SPEC_BY_NAME[name]
        wrong_type = _type_mismatch(inputs.authored[name], spec)
        for time in authored_times([source], time_range):
            raw = source.Get(time)
            if raw is None:
                continue
            value = usd_value(raw)
            if wrong_type and not _fits_kind(spec, value):
                continue  # SparkleInputType reports a value of the wrong kind
            why = spec.check(value)
            if why is None:
                continue
            message = (f"{spec.name} {why}: {spec.consequence}; the "
                       f"renderer refuses the material (read_sparkle_params raises). Fix: "
                       f"author a value {spec.range_text()} (schema fallback "
                       f"{spec.default!r}).")
            problems.append(Problem(INPUT_RANGE, ERROR, message, str(prim.GetPath()),
                                    spec.attr_name, time_value(time),
                                    attribute_layer(source, time)))
    return problems


def _draws_sparkle(method: str) -> bool:
    """Whether `method` draws a sparkle; an unknown token (reported by the range rule) counts
    as one, so the other rules still look at the material."""
    return method not in methods.names() or methods.get(method).sparkles


def sparkle_fraction(tau: float, seed_count: int, instance_count: int) -> float:
    """Expected fraction of shading points that land on a flake, at normal incidence.

    Within a cell the offset `dp` is uniform over a unit cube that always contains the flake
    sphere of radius sqrt(tau) < 0.25, so one (seed, instance) pair hits with probability
    (4/3) pi tau^1.5; the pairs are independent. The LOD keeps cells at a constant size on
    screen, and shading is point-sampled per pixel, so this fraction does not depend on distance.
    """
    single = min(1.0, 4.0 / 3.0 * math.pi * tau ** 1.5)
    return 1.0 - (1.0 - single) ** (seed_count * instance_count)


def check_flakes_cover_everything(prim: Usd.Prim, time_range: UsdValidation.ValidationTimeRange
                                  ) -> list[Problem]:
    """tau >= 1 makes every flake as large as its grid cell: every pixel sparkles.

    A warning, not an error: the model still evaluates without numerical trouble, each input is
    within its own range, and a uniform glittering sheen may be meant (a dense coat seen close
    up). `usdsparkle validate --strict` fails on it.
    """
    inputs = _Inputs(prim)
    problems = []
    for time in inputs.times(("scale", "size"), time_range):
        values = inputs.valid_values(("scale", "size"), time)
        if values is None or not _draws_sparkle(inputs.value("method", time)):
            continue
        scale, size = values["scale"], values["size"]
        tau = tau_of(scale, size)
        if tau < 1.0:
            continue
        message = (f"tau = size * scale^2 / 75000 = {tau:.3g} >= 1 (scale {scale:g}, size "
                   f"{size:g}): every flake is as large as its grid cell, so "
                   f"every pixel sparkles and the material looks like a uniform sheen instead "
                   f"of glitter. Fix: keep size * scale^2 below 75000, e.g. scale < "
                   f"{math.sqrt(TAU_DIVISOR / size):.4g} at size {size:g} "
                   f"(paper: scale 75, size 1, tau 0.075).")
        blame = inputs.blame(("scale", "size"), time)
        problems.append(Problem(FLAKES_COVER_EVERYTHING, WARNING, message, str(prim.GetPath()),
                                SPEC_BY_NAME[blame].attr_name, time_value(time),
                                inputs.layer(blame, time)))
    return problems


def _zero_factor(name: str, what: str) -> tuple[tuple[str, ...], Callable[[dict], str | None]]:
    def why(values: dict) -> str | None:
        value = values[name]
        zero = all(c == 0 for c in value) if isinstance(value, tuple) else value == 0
        return f"{name} is 0: {what}, so no flake is ever visible" if zero else None
    return (name,), why


def drawn_flake_layers(method: str, seed_count: int, grid_count: int) -> tuple[int, int]:
    """(seeds, grid instances) of multi-grid flakes the renderer really draws for `method`:
    the registry's fixed counts (wang2016 draws one seed on one instance whatever seedCount
    and gridCount say), the glint methods none, as the renderer and the reference."""
    if method not in methods.names():
        return seed_count, grid_count
    grids, seeds = methods.get(method).drawn_layers(grid_count, seed_count)
    return seeds, grids


def _tiny_flakes(values: dict) -> str | None:
    seeds, instances = drawn_flake_layers(values["method"], values["seedCount"],
                                          values["gridCount"])
    if seeds == 0:
        return None  # a glint method: scale and size do not size its glints
    tau = tau_of(values["scale"], values["size"])
    fraction = sparkle_fraction(tau, seeds, instances)
    if fraction * FRAME_PIXELS >= 1.0:
        return None
    return (f"tau = size * scale^2 / 75000 = {tau:.3g} (scale {values['scale']:g}, size "
            f"{values['size']:g}): flakes are so small that a shading point lands on one with "
            f"probability {fraction:.2g}, less than one sparkling pixel in a 4K frame filled "
            f"with the material at any distance (the LOD keeps cells a constant size on screen)."
            f" Raise scale or size (paper: scale 75, size 1, tau 0.075)")


def _short_fade(values: dict) -> str | None:
    fade = values["fadeDistance"]
    if not 0.0 < fade < MIN_FADE_DISTANCE:
        return None
    return (f"fadeDistance is {fade:g} m: flake brightness halves every {fade:g} m, so flakes "
            f"are dimmed below 1/1000 within 10 cm of the camera. Use 0 (no fade) or a "
            f"distance in metres at the scale of the scene")


# (inputs read, test) for each way a sparkle can vanish; the first authored input is blamed.
_INVISIBLE_CHECKS = (
    _zero_factor("intensity", "the sparkle radiance is multiplied by the intensity"),
    _zero_factor("peak", "every flake's intensity is peak * ((tau - delta)/tau)^falloff"),
    _zero_factor("specular", "the Ward term is proportional to sqrt(specular)"),
    _zero_factor("color", "the sparkle radiance is multiplied by the colour"),
    (("scale", "size", "seedCount", "gridCount"), _tiny_flakes),
    (("fadeDistance",), _short_fade),
)


def check_invisible(prim: Usd.Prim, time_range: UsdValidation.ValidationTimeRange
                    ) -> list[Problem]:
    """Values that leave nothing to sparkle (zero intensity, peak, specular or colour, flakes
    far too small to hit a pixel, a fade shorter than a centimetre), unless `method` is
    "none", which turns the sparkle off on purpose."""
    inputs = _Inputs(prim)
    problems = []
    for names, why in _INVISIBLE_CHECKS:
        if not any(n in inputs.sources for n in names):
            continue  # the fallbacks always sparkle
        needed = names + ("method",)
        for time in inputs.times(needed, time_range):
            values = inputs.valid_values(needed, time)
            if values is None or not _draws_sparkle(values["method"]):
                continue
            reason = why(values)
            if reason is None:
                continue
            blame = inputs.blame(names, time)
            attr_name = SPEC_BY_NAME[blame].attr_name
            message = (f"{reason}. If the material should not sparkle, set "
                       f"inputs:sparkle:method to \"none\" instead.")
            problems.append(Problem(INVISIBLE, WARNING, message, str(prim.GetPath()),
                                    attr_name, time_value(time), inputs.layer(blame, time)))
    return problems


def check_on_material(prim: Usd.Prim, time_range: UsdValidation.ValidationTimeRange
                      ) -> list[Problem]:
    """SparkleMaterialAPI belongs on a UsdShade Material; anywhere else it is ignored."""
    if prim.IsA(UsdShade.Material) or not has_sparkle(prim):
        return []
    kind = prim.GetTypeName() or "typeless"
    message = (f"SparkleMaterialAPI is applied to a {kind} prim: the renderer reads sparkle "
               f"inputs only from the Material bound to a gprim, so these inputs are ignored. "
               f"Fix: remove the API from this prim and apply it to its Material "
               f"(usdsparkle author FILE --material /Looks/Name).")
    return [Problem(ON_NON_MATERIAL, ERROR, message, str(prim.GetPath()), None, None,
                    api_schema_layer(prim, SCHEMA_NAME))]


def check_unknown_inputs(prim: Usd.Prim, time_range: UsdValidation.ValidationTimeRange
                         ) -> list[Problem]:
    """An authored inputs:sparkle:* attribute that is not a schema input is a misspelling:
    the renderer ignores it and the fallback applies (the loader warns with the same words)."""
    from ..material import unknown_sparkle_inputs
    problems = []
    for attr_name, message in unknown_sparkle_inputs(prim):
        text = message.split(": ", 1)[1]
        problems.append(Problem(UNKNOWN_INPUT, ERROR, text, str(prim.GetPath()), attr_name, None,
                                declaring_layer(prim.GetAttribute(attr_name))))
    return problems


def _method_times(inputs: _Inputs, time_range: UsdValidation.ValidationTimeRange
                  ) -> list[tuple[Usd.TimeCode, methods.Method]]:
    """(time, method) for each authored time of the method token (the fallback's once when it
    is unauthored) and a registered method; unknown tokens are the range rule's."""
    found, seen = [], set()
    times = inputs.times(("method",), time_range) if "method" in inputs.sources else \
        [Usd.TimeCode.Default()]
    for time in times:
        name = inputs.value("method", time)
        if isinstance(name, str) and name in methods.names() and name not in seen:
            seen.add(name)
            found.append((time, methods.get(name)))
    return found


def _fix_target(layer: str | None) -> str:
    return layer if layer and not Sdf.Layer.IsAnonymousLayerIdentifier(layer) else "FILE"


def check_method_api(prim: Usd.Prim, time_range: UsdValidation.ValidationTimeRange
                     ) -> list[Problem]:
    """A material whose method has inputs of its own has that method's applied API (an asset
    authored before the method APIs existed has the inputs under SparkleMaterialAPI alone:
    usdsparkle still reads them, but they get no schema fallbacks, types or docs in other USD
    tools). A warning, with the command that applies the API."""
    from ..material import missing_method_apis
    if not prim.IsA(UsdShade.Material):
        return []  # SparkleOnNonMaterial reports it; no method API can be applied there
    inputs = _Inputs(prim)
    problems = []
    for time, method in _method_times(inputs, time_range):
        missing = missing_method_apis(prim, method)
        if not missing:
            continue
        layer = inputs.layer("method", time)
        own = [s.attr_name for s in PARAMETERS if s.api in missing and s.name in inputs.authored]
        held = (f"its authored inputs ({', '.join(own)}) are read as plain attributes"
                if own else "its inputs have no schema fallbacks")
        apply = " and ".join(f'ApplyAPI("{api}")' for api in methods.apis_to_apply(method))
        message = (f"inputs:sparkle:method is {method.name}, whose inputs "
                   f"are declared by "
                   f"{' and '.join(missing)}, not applied to this Material: {held}, so USD "
                   f"tools that follow the schema see no type, fallback or doc for them. "
                   f"Fix: usdsparkle author {_fix_target(layer)} --material {prim.GetPath()} "
                   f"--set method={method.name} (applies it), or prim.{apply} in the layer "
                   f"that sets the method.")
        problems.append(Problem(METHOD_API, WARNING, message, str(prim.GetPath()),
                                SPEC_BY_NAME["method"].attr_name, time_value(time), layer))
    return problems


def check_unread_method_inputs(prim: Usd.Prim, time_range: UsdValidation.ValidationTimeRange
                               ) -> list[Problem]:
    """Peer-method inputs authored, or peer-method APIs applied, on a material whose method does
    not read them (a paper-method material carrying research knobs): the renderer ignores them.
    A warning per input and per API."""
    inputs = _Inputs(prim)
    peer = [SPEC_BY_NAME[n] for n in inputs.authored if SPEC_BY_NAME[n].api != SCHEMA_NAME]
    # APIs the prim's own apiSchemas name (not those that come in as another's built-ins)
    applied = [(m, layer) for m in methods.method_apis()
               if (layer := api_schema_layer(prim, m.api)) is not None]
    if not peer and not applied:
        return []
    problems = []
    for time, method in _method_times(inputs, time_range):
        for spec in peer:
            if methods.reads_input(method, spec.name):
                continue
            owner = methods.input_owner(spec.name)
            readers = " and ".join(m.name for m in methods.all_methods()
                                   if methods.reads_input(m, spec.name))
            message = (f"{spec.attr_name} is an input of {readers} ({spec.api}), but "
                       f"inputs:sparkle:method is {method.name}, which does not read it: the "
                       f"renderer ignores it, and a {method.name} material should carry only "
                       f"its method's inputs. Fix: remove it, or set method={owner.name} if "
                       f"that method was meant (usdsparkle author FILE --material "
                       f"{prim.GetPath()} --set method={owner.name}).")
            problems.append(Problem(UNREAD_INPUT, WARNING, message, str(prim.GetPath()),
                                    spec.attr_name, time_value(time),
                                    declaring_layer(inputs.authored[spec.name])))
        needed = methods.required_apis(method) + methods.apis_to_apply(method)
        for owner, layer in applied:
            if owner.api in needed:
                continue
            message = (f"{owner.api} is applied, but inputs:sparkle:method is {method.name}, "
                       f"which reads none of its inputs: the renderer ignores them, and a "
                       f"{method.name} material should carry only its method's API. Fix: "
                       f"remove {owner.api} from the prim's apiSchemas "
                       f'(prim.RemoveAPI("{owner.api}")), or set method={owner.name} if that '
                       f"method was meant.")
            problems.append(Problem(UNREAD_INPUT, WARNING, message, str(prim.GetPath()), None,
                                    time_value(time), layer))
    return problems
