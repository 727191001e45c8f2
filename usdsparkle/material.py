"""Apply SparkleMaterialAPI to a UsdShade.Material and read its parameters back at a time code."""
from __future__ import annotations

import difflib
from typing import Any, Mapping

from pxr import Gf, Sdf, Usd, UsdShade

from .core import methods
from .core.params import (PARAMETERS, SPEC_BY_FIELD, SPEC_BY_NAME, ParamSpec, SparkleParams,
                     inputs_of_method)
from .plugin import SCHEMA_NAME

_SDF_TYPES = {
    "float": Sdf.ValueTypeNames.Float,
    "int": Sdf.ValueTypeNames.Int,
    "color3f": Sdf.ValueTypeNames.Color3f,
    "token": Sdf.ValueTypeNames.Token,
}


class SparkleParamError(ValueError):
    """A sparkle input on a prim holds a value the model cannot use."""

    def __init__(self, prim_path: str, attr_name: str, message: str, layer: str | None = None):
        self.prim_path = prim_path
        self.attr_name = attr_name
        self.layer = layer
        where = f"{layer}: " if layer else ""
        super().__init__(f"{where}{prim_path}.{attr_name}: {message}")


def has_sparkle(prim: Usd.Prim) -> bool:
    """True when SparkleMaterialAPI is applied to `prim`."""
    return prim.IsValid() and SCHEMA_NAME in prim.GetAppliedSchemas()


def authoring_clashes(prim: Usd.Prim, names) -> list[str]:
    """Why each of the inputs `names` (schema short names) cannot be authored on `prim` as the
    schema's type: an existing opinion in some layer declares it with another value type (a
    `string inputs:sparkle:scale`), or the name is taken by a relationship. Writing a float
    over such an opinion would leave a layer that USD cannot parse or a value no tool reads.
    Empty when every input can be authored."""
    clashes = []
    for name in names:
        spec = SPEC_BY_NAME[name]
        expected = _SDF_TYPES[spec.usd_type]
        prop = prim.GetProperty(spec.attr_name)
        if not prop:
            continue
        for prop_spec in prop.GetPropertyStack(Usd.TimeCode.Default()):
            layer = prop_spec.layer.identifier
            if not isinstance(prop_spec, Sdf.AttributeSpec):
                clashes.append(f"{prim.GetPath()}.{spec.attr_name} is a relationship in "
                               f"{layer}, not a {expected} attribute")
                break
            if prop_spec.typeName.type != expected.type:
                clashes.append(f"{prim.GetPath()}.{spec.attr_name} is declared "
                               f"{prop_spec.typeName} in {layer}, the schema declares "
                               f"{expected}: a {spec.usd_type} value cannot be written over "
                               f"that opinion (fix or remove the {prop_spec.typeName} "
                               f"declaration first)")
                break
    return clashes


def _to_usd(spec: ParamSpec, value: Any) -> Any:
    if spec.usd_type == "color3f":
        return Gf.Vec3f(*(float(c) for c in value))
    if spec.usd_type == "int":
        return int(value)
    if spec.usd_type == "float":
        return float(value)
    return str(value)


def apply_sparkle(material: UsdShade.Material | Usd.Prim,
                  values: SparkleParams | Mapping[str, Any] | None = None,
                  time: Usd.TimeCode | float | None = None) -> UsdShade.Material:
    """Apply SparkleMaterialAPI to `material`, and the applied API of its method where the
    method has inputs of its own (SparkleDeliot2023API for deliot2023), and author the values.

    `values` is a SparkleParams (every input its method reads is authored: the paper's, and
    the method's own; a paper-method material carries no peer knobs) or a mapping keyed by
    schema short name (`roughnessX`) or field name (`roughness_x`), of which only the given
    keys are authored; the rest keep the schema fallbacks. `time` authors time samples instead
    of defaults. Raises ValueError for a prim that is not a Material, an unknown name, an
    out-of-range value, a peer input the material's method does not read, or an input whose
    existing opinion has another type (`authoring_clashes`), before anything is written.
    """
    prim = material.GetPrim() if isinstance(material, UsdShade.Material) else material
    if not prim.IsA(UsdShade.Material):
        raise ValueError(f"{prim.GetPath()}: SparkleMaterialAPI applies only to Material prims, "
                         f"not {prim.GetTypeName() or 'typeless prims'}")
    if values is None:
        items: dict[str, Any] = {}
    elif isinstance(values, SparkleParams):
        method = methods.get(values.method)
        items = {spec.name: getattr(values, spec.field) for spec in inputs_of_method(method)}
    else:
        items = {}
        for key, value in values.items():
            spec = SPEC_BY_NAME.get(key) or SPEC_BY_FIELD.get(key)
            if spec is None:
                raise ValueError(f"unknown sparkle input {key!r}; known: "
                                 + ", ".join(p.name for p in PARAMETERS))
            items[spec.name] = value
    for name, value in items.items():
        why = SPEC_BY_NAME[name].check_storable(value)
        if why is not None:
            raise ValueError(f"{name}: {why}")
    method = _method_after(prim, items, time)
    if method is not None:
        unread = [name for name in items if not methods.reads_input(method, name)]
        if unread:
            raise ValueError(unread_inputs_message(prim, method, unread))
    clashes = authoring_clashes(prim, items)
    if clashes:
        raise ValueError("; ".join(clashes))
    if SCHEMA_NAME not in prim.GetAppliedSchemas():
        prim.AddAppliedSchema(SCHEMA_NAME)
    if method is not None:
        apply_method_apis(prim, method)
    mat = UsdShade.Material(prim)
    for name, value in items.items():
        author_sparkle_input(mat, SPEC_BY_NAME[name], value, time)
    return mat


def material_method(prim: Usd.Prim, time: Usd.TimeCode | float | None = None
                    ) -> methods.Method | None:
    """The registry record of the material's `inputs:sparkle:method` at `time` (the default
    when None; the fallback when unauthored); None for a token no registered method has."""
    tc = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    value = _input_value(UsdShade.Material(prim), SPEC_BY_NAME["method"], tc)
    name = SPEC_BY_NAME["method"].default if value is None else str(value)
    return methods.get(name) if name in methods.names() else None


def _method_after(prim: Usd.Prim, items: Mapping[str, Any],
                  time: Usd.TimeCode | float | None) -> methods.Method | None:
    """The method the material has once `items` are authored."""
    if "method" in items:
        return methods.get(items["method"])
    return material_method(prim, time)


def unread_inputs_message(prim: Usd.Prim, method: methods.Method, names) -> str:
    """Why peer inputs are refused on a material whose method does not read them (the words of
    `author` and the viewer)."""
    parts = []
    for name in names:
        readers = [m.name for m in methods.all_methods() if methods.reads_input(m, name)]
        parts.append(f"{name} is an input of {' and '.join(readers)} "
                     f"({methods.api_of_input(name)})")
    owner = methods.input_owner(names[0])
    return (f"{prim.GetPath()}: " + "; ".join(parts) + f", not of the material's method "
            f"{method.name}: a material carries only the inputs its method reads. Set "
            f"method={owner.name} with it (e.g. usdsparkle author FILE --material "
            f"{prim.GetPath()} --set method={owner.name} --set {names[0]}=...)")


def missing_method_apis(prim: Usd.Prim, method: methods.Method) -> list[str]:
    """The applied APIs `method` needs that `prim` lacks (empty when all are applied)."""
    applied = set(prim.GetAppliedSchemas())
    return [api for api in methods.required_apis(method) if api not in applied]


def apply_method_apis(prim: Usd.Prim, method: methods.Method) -> tuple[str, ...]:
    """Apply the APIs `method` needs and `prim` lacks, on the stage's edit target; returns the
    names added (the viewer's undo removes them again)."""
    added = []
    if missing_method_apis(prim, method):
        applied = set(prim.GetAppliedSchemas())
        for api in methods.apis_to_apply(method):
            if api not in applied:
                prim.AddAppliedSchema(api)
                added.append(api)
    return tuple(added)


def author_sparkle_input(material: UsdShade.Material, spec: ParamSpec, value: Any,
                         time: Usd.TimeCode | float | None = None) -> None:
    """Author one already-checked sparkle input on the stage's edit target (a time sample at
    `time`, else the default): the one place `author` and the viewer write a value."""
    when = Usd.TimeCode.Default() if time is None else Usd.TimeCode(time)
    inp = material.CreateInput(f"sparkle:{spec.name}", _SDF_TYPES[spec.usd_type])
    inp.Set(_to_usd(spec, value), when)


def _from_usd(spec: ParamSpec, value: Any) -> Any:
    if spec.usd_type == "color3f":
        return tuple(float(c) for c in value)
    if spec.usd_type == "token":
        return str(value)
    if spec.usd_type == "int":
        return int(value) if float(value) == int(value) else float(value)
    return float(value)


def _input_value(mat: UsdShade.Material, spec: ParamSpec, tc: Usd.TimeCode) -> Any:
    """The sparkle input's value at `tc`, read through its connection (the value-producing
    attribute) where it has one; None when nothing is authored."""
    inp = mat.GetInput(f"sparkle:{spec.name}")
    if not inp:
        return None
    attrs = inp.GetValueProducingAttributes()
    return (attrs[0] if attrs else inp.GetAttr()).Get(tc)


def read_sparkle_values(prim: Usd.Prim, time: Usd.TimeCode | float = Usd.TimeCode.Default()
                        ) -> dict[str, Any]:
    """Raw values of every sparkle input at `time`, keyed by field name (schema fallbacks for
    inputs that are not authored). Values are not range-checked here."""
    mat = UsdShade.Material(prim)
    tc = time if isinstance(time, Usd.TimeCode) else Usd.TimeCode(time)
    out: dict[str, Any] = {}
    for spec in PARAMETERS:
        value = _input_value(mat, spec, tc)
        if value is None:
            value = spec.default
        try:
            out[spec.field] = _from_usd(spec, value)
        except (TypeError, ValueError):
            raise SparkleParamError(str(prim.GetPath()), spec.attr_name,
                                    f"value {value!r} is not a {spec.usd_type}"
                                    f"{_time_text(time)}") from None
    return out


def _time_text(time: Usd.TimeCode | float) -> str:
    tc = time if isinstance(time, Usd.TimeCode) else Usd.TimeCode(time)
    return "" if tc.IsDefault() else f" at time {tc.GetValue():g}"


def sparkle_value_problems(prim: Usd.Prim, values: Mapping[str, Any],
                           time: Usd.TimeCode | float = Usd.TimeCode.Default()
                           ) -> list[tuple[str, str]]:
    """(attribute name, why) for every sparkle value of `values` (read_sparkle_values) that the
    model cannot use, each with its time; empty when all are valid."""
    when = _time_text(time)
    return [(SPEC_BY_FIELD[field].attr_name, f"{why}{when}")
            for field, value in values.items()
            if (why := SPEC_BY_FIELD[field].check(value)) is not None]


def unknown_sparkle_inputs(prim: Usd.Prim) -> list[tuple[str, str]]:
    """(attribute name, message) for each authored `inputs:sparkle:*` attribute that is not a
    schema input (a misspelling such as inputs:sparkle:sclae): the renderer ignores it and the
    fallback applies. The loader warns and validate reports with these words."""
    found = []
    for attr in prim.GetAuthoredAttributes():
        name = attr.GetName()
        if not name.startswith("inputs:sparkle:") or name[len("inputs:sparkle:"):] in SPEC_BY_NAME:
            continue
        short = name[len("inputs:sparkle:"):]
        close = difflib.get_close_matches(short, list(SPEC_BY_NAME), n=1, cutoff=0.6)
        hint = f" (did you mean inputs:sparkle:{close[0]}?)" if close else ""
        found.append((name, f"{prim.GetPath()}: {name} is not a sparkle input{hint}; the "
                            f"renderer ignores it and uses the schema fallback"))
    return found


def read_sparkle_params(prim: Usd.Prim | UsdShade.Material,
                        time: Usd.TimeCode | float = Usd.TimeCode.Default()) -> SparkleParams:
    """The material's SparkleParams at `time` (time-sampled inputs are read per time).

    Raises SparkleParamError naming the prim and every attribute whose value is out of range
    (the first one in `attr_name`), with the time.
    """
    prim = prim.GetPrim() if isinstance(prim, UsdShade.Material) else prim
    values = read_sparkle_values(prim, time)
    problems = sparkle_value_problems(prim, values, time)
    if problems:
        layer = prim.GetStage().GetRootLayer().identifier if prim.GetStage() else None
        first_attr, first_why = problems[0]
        more = "".join(f"; {prim.GetPath()}.{attr}: {why}" for attr, why in problems[1:])
        raise SparkleParamError(str(prim.GetPath()), first_attr, first_why + more, layer)
    return SparkleParams(**values)
