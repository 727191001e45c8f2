"""The method registry: one record per sparkle method, the only place a method is described.

The renderer (which code a variant compiles, which uniforms it writes), the reference (which
float64 function evaluates it), validation (how many flake layers it draws), the bench,
stability and the CLI all read these records; a method name appears as a literal only here
(tests/test_methods_registry.py checks it), in the schema's tokens and in shader file names.
docs/adding-a-method.md says how to add one.

`reference`, `uniforms`, `bound` and `lobes` name functions as "module:function" strings, resolved
on use (`resolve`), so this module imports nothing above numpy.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Callable, Mapping

# Light kinds a delta-direction glint model can take (docs/methods.md, "Light kinds"): sphere
# lights are evaluated from their centre (as every method of this renderer does) and a distant
# light is a delta direction. Rect, disk and dome lights give no Deliot glints (the paper's
# restriction; the hybrid hands them to the multi-grid term).
POINT_LIGHT_KINDS = ("point", "sphere", "distant")
# Methods that evaluate a BRDF at one light direction also take rect and disk lights, from
# their centre as the multi-grid model does (docs/model.md). A dome gives them no glints: its
# one mirror direction would put every cell at its NDF's peak, while the many flakes of a pixel
# seeing a uniform environment average out to the smooth lobe.
AREA_LIGHT_KINDS = ("rect", "disk")
DIRECTIONAL_LIGHT_KINDS = POINT_LIGHT_KINDS + AREA_LIGHT_KINDS
ALL_LIGHT_KINDS = DIRECTIONAL_LIGHT_KINDS + ("dome",)
# The block switch of the generic method slot of shaders/glints.glsl: a method whose record
# turns it on has its `shader` file included there (docs/adding-a-method.md).
METHOD_SLOT = "GLINT_METHOD"
# The applied API that holds the paper's inputs and the method token. A method with inputs of
# its own gets an applied API of its own beside it (`Method.api`), so that a material using the
# paper's method carries none of the peer methods' knobs.
MATERIAL_API = "SparkleMaterialAPI"


@dataclass(frozen=True)
class Method:
    """What one sparkle method is: the code it compiles, its fixed counts, its light kinds,
    its reference and uniforms, its own inputs and presets."""

    name: str                                  # the `inputs:sparkle:method` token
    summary: str                               # how the schema's method doc describes it
    multigrid: bool = False                    # runs the multi-grid flake sum (sparkle.glsl)
    shader: str | None = None                  # shaders/ file of its own (glint) code
    shader_defines: tuple[str, ...] = ()       # block switches it turns on (surface.frag.glsl)
    layers: tuple[int, int] | None = None      # (grid instances, seeds) it always draws
    qualities: bool = False                    # honours the `quality` token (docs/quality.md)
    wang_view: bool = False                    # Wang & Bowles' view term p_v v/|v| and unlit
    light_kinds: tuple[str, ...] = ALL_LIGHT_KINDS  # lights its own (glint) term takes
    reference: str | None = None               # "module:function" of its float64 glint term
    uniforms: str | None = None                # "module:function": its extra per-draw uniforms
    bound: str | None = None                   # "module:function": its glint term's peak
    lobes: str | None = None                   # "module:function": its lobes' slope widths
    # Schema-name prefixes ("deliot:") of the inputs it reads beyond the paper's. The first
    # registered method that reads a prefix owns it: its applied API (`api`) declares them.
    inputs: tuple[str, ...] = ()
    presets: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    bench_default: bool = False                # timed by `usdsparkle bench` by default

    @property
    def sparkles(self) -> bool:
        """Whether it draws any sparkle at all (`none` draws base shading only)."""
        return self.multigrid or self.glint

    @property
    def glint(self) -> bool:
        """Whether it runs a glint (peer) shader and reference (docs/methods.md)."""
        return self.shader is not None

    @property
    def pure_glint(self) -> bool:
        """A glint method without any multi-grid code."""
        return self.glint and not self.multigrid

    @property
    def api(self) -> str | None:
        """Name of the applied API schema that holds this method's own inputs
        (SparkleDeliot2023API for deliot2023); None for a method that owns none."""
        if not self.own_inputs:
            return None
        return f"Sparkle{self.name[:1].upper()}{self.name[1:]}API"

    @property
    def own_inputs(self) -> tuple[str, ...]:
        """The prefixes of `inputs` that this method owns (no method registered before it
        reads them): its API declares the inputs under them."""
        return tuple(p for p in self.inputs if input_owner(p) is self)

    def split_lights(self, lights) -> tuple[list, list]:
        """(the lights its own (glint) term takes, the others), by `light_kinds`: the
        float64 references read this, as the shader's light-kind switches do (a light is
        anything with a `kind`, e.g. scene.types.LightData)."""
        taken = [light for light in lights if light.kind in self.light_kinds]
        return taken, [light for light in lights if light.kind not in self.light_kinds]

    def drawn_layers(self, grid_count: int, seed_count: int) -> tuple[int, int]:
        """(grid instances, seeds) of multi-grid flakes the renderer draws for authored counts."""
        if not self.multigrid:
            return 0, 0
        return self.layers if self.layers is not None else (grid_count, seed_count)


def _preset(**values: Any) -> Mapping[str, Any]:
    return MappingProxyType(values)


PAPER = Method(
    "multigrid", "multigrid (the paper)", multigrid=True, qualities=True, bench_default=True)
WANG = Method(
    "wang2016", "wang2016 (single grid, one instance)", multigrid=True, layers=(1, 1),
    wang_view=True, inputs=("wang:",), bench_default=True,
    presets={
        # Wang & Bowles 2016 as published: sparkle added whatever the lights.
        "wang2016-unlit": _preset(method="wang2016", **{"wang:lighting": "unlit"}),
        # The 2025 paper's Wang & Bowles baseline: lit by the Ward term like the multigrid model.
        "wang2016-ward": _preset(method="wang2016", **{"wang:lighting": "ward"}),
    })
DELIOT = Method(
    "deliot2023", "deliot2023 (Deliot & Belcour 2023 binomial glints, point and distant lights)",
    shader="deliot2023.glsl", shader_defines=("GLINT_DELIOT",), light_kinds=POINT_LIGHT_KINDS,
    reference="usdsparkle.reference.deliot2023:deliot_radiance",
    bound="usdsparkle.reference.deliot2023:deliot_peak",
    lobes="usdsparkle.reference.deliot2023:deliot_lobes",
    uniforms="usdsparkle.peers.uniforms:deliot_uniforms", inputs=("deliot:",),
    presets={
        # usdsparkle's defaults for the Deliot & Belcour method (core/params.py fallbacks).
        "deliot2023": _preset(method="deliot2023"),
        # The constants of Deliot & Belcour's own code: microfacet roughness 0.005, log density
        # 16 (per UV^2 there, per m^2 here), screen-space scale 1.5, density randomisation 2.
        "deliot2023-authors": _preset(method="deliot2023", **{
            "deliot:screenSpaceScale": 1.5, "deliot:logMicrofacetDensity": 16.0,
            "deliot:microfacetRoughness": 0.005, "deliot:densityRandomization": 2.0}),
    })
HYBRID = Method(
    "hybrid", "hybrid (deliot2023 near the camera, multigrid far away and under other lights)",
    multigrid=True, shader="glints.glsl", shader_defines=("GLINT_DELIOT", "HYBRID"),
    light_kinds=POINT_LIGHT_KINDS, reference="usdsparkle.reference.glints:hybrid_radiance",
    bound="usdsparkle.reference.glints:hybrid_peak",
    lobes="usdsparkle.reference.deliot2023:deliot_lobes",
    uniforms="usdsparkle.peers.uniforms:hybrid_uniforms", inputs=("deliot:", "hybrid:"))
ZIRR = Method(
    "zirr2016", "zirr2016 (Zirr & Kaplanyan 2016 biscale glints)",
    shader="zirr2016.glsl", shader_defines=("GLINT_ZIRR",), light_kinds=DIRECTIONAL_LIGHT_KINDS,
    reference="usdsparkle.reference.zirr2016:zirr_radiance",
    bound="usdsparkle.reference.zirr2016:zirr_peak",
    lobes="usdsparkle.reference.zirr2016:zirr_lobes",
    uniforms="usdsparkle.peers.uniforms:zirr_uniforms", inputs=("zirr:",),
    presets={
        # The defaults of Zirr & Kaplanyan's shading code ("snow"): total roughness 0.6 (meso
        # sqrt(0.6^2 - mu^2) = 0.5998), microfacet roughness 0.0144, density 5e8 (per UV^2
        # there, per m^2 here: ln 5e8 = 20.03), size variation 100, dynamic range 5e4. Their
        # search cone (0.01) is not implemented.
        "zirr2016-authors": _preset(method="zirr2016", **{
            "roughnessX": 0.5998, "roughnessY": 0.5998, "zirr:microRoughness": 0.0144,
            "zirr:logMicrodetailDensity": 20.03, "zirr:sizeVariation": 100.0,
            "zirr:dynamicRange": 5.0e4}),
    })
CHERMAIN = Method(
    "chermain2020", "chermain2020 (Chermain et al. 2020 dictionary glints)",
    shader="chermain2020.glsl", shader_defines=("GLINT_CHERMAIN",),
    light_kinds=DIRECTIONAL_LIGHT_KINDS,
    reference="usdsparkle.reference.chermain2020:chermain_radiance",
    bound="usdsparkle.reference.chermain2020:chermain_peak",
    lobes="usdsparkle.reference.chermain2020:chermain_lobes",
    uniforms="usdsparkle.peers.uniforms:chermain_uniforms", inputs=("chermain:",))
NONE = Method("none", "none (base shading only)", bench_default=True)

_REGISTRY: dict[str, Method] = {}


def register(method: Method) -> Method:
    """Add a method (docs/adding-a-method.md). Its name must be new."""
    if method.name in _REGISTRY:
        raise ValueError(f"method {method.name!r} is already registered")
    _REGISTRY[method.name] = method
    return method


def unregister(name: str) -> None:
    """Remove a method registered by `register` (tests register toy methods)."""
    _REGISTRY.pop(name)


for _m in (PAPER, WANG, DELIOT, HYBRID, ZIRR, CHERMAIN, NONE):
    register(_m)


def all_methods() -> tuple[Method, ...]:
    """Every registered method, in registration order (the schema's token order)."""
    return tuple(_REGISTRY.values())


def names() -> tuple[str, ...]:
    return tuple(_REGISTRY)


def get(name: str) -> Method:
    """The record of a method (KeyError names the known ones)."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise KeyError(f"unknown sparkle method {name!r}; known: {', '.join(_REGISTRY)}") from None


def shader_switches() -> tuple[str, ...]:
    """Every method block switch, in a fixed order: a variant sets each to 0 or 1."""
    return tuple(dict.fromkeys(d for m in _REGISTRY.values() for d in m.shader_defines))


def input_prefix(input_name: str) -> str:
    """The method prefix of a schema input name ("deliot:" for "deliot:screenSpaceScale"; ""
    for the paper's inputs, which SparkleMaterialAPI holds)."""
    head, sep, _ = input_name.rpartition(":")
    return head + sep


def input_owner(input_name: str) -> Method | None:
    """The method whose applied API declares the input (or every input under the prefix):
    the first registered method that reads its prefix; None for the paper's inputs."""
    prefix = input_prefix(input_name)
    if not prefix:
        return None
    for method in _REGISTRY.values():
        if prefix in method.inputs:
            return method
    raise KeyError(f"no registered method reads the inputs {prefix}*")


def api_of_input(input_name: str) -> str:
    """The applied API schema that declares a schema input."""
    owner = input_owner(input_name)
    return MATERIAL_API if owner is None else owner.api


def reads_input(method: Method, input_name: str) -> bool:
    """Whether `method` reads the input (every method reads the paper's inputs' values from
    the same material; the prefixed ones only the methods listing the prefix)."""
    prefix = input_prefix(input_name)
    return not prefix or prefix in method.inputs


def required_apis(method: Method) -> tuple[str, ...]:
    """The applied APIs (beside SparkleMaterialAPI) whose inputs `method` reads, in the order
    of its `inputs`: a material with this method needs every one of them."""
    return tuple(dict.fromkeys(input_owner(p).api for p in method.inputs))


def included_apis(method: Method) -> tuple[str, ...]:
    """The APIs `method`'s own API includes (built-in API schemas): those of the inputs it
    reads but another method owns (the hybrid's API includes SparkleDeliot2023API)."""
    if method.api is None:
        return ()
    return tuple(api for api in required_apis(method) if api != method.api)


def apis_to_apply(method: Method) -> tuple[str, ...]:
    """What authoring applies for `method`: its own API, which includes the others it needs,
    or, for a method that owns no inputs, the APIs of the inputs it reads."""
    return (method.api,) if method.api is not None else required_apis(method)


def method_apis() -> tuple[Method, ...]:
    """The methods that own inputs, hence have an applied API, in registration order."""
    return tuple(m for m in _REGISTRY.values() if m.api is not None)


def resolve(target: str) -> Callable:
    """The function a "module:function" string names."""
    module, _, name = target.partition(":")
    return getattr(importlib.import_module(module), name)
