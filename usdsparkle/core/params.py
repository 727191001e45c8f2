"""Sparkle material parameters: the Python side of `SparkleMaterialAPI`.

`PARAMETERS` is the one table that ties each schema input (`inputs:sparkle:<name>`) to its
`SparkleParams` field, value type and valid range. The schema file `schemas/schema.usda`
carries the same fallbacks; a test checks that the two agree.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Callable

from . import methods

SPACES = ("object", "world")
SWITCHES = ("on", "off")
# wang2016's lighting: ward (the 2025 paper's baseline: the flakes times the Ward term of each
# light) or unlit (Wang & Bowles 2016: the sparkle is added independently of the lights).
WANG_LIGHTINGS = ("ward", "unlit")
# Methods the renderer implements, in the registry's order (core/methods.py). "none" renders
# base shading only.
METHODS = methods.names()
# Quality modes of the multigrid method (docs/quality.md): paper is the paper's method exactly.
QUALITIES = ("paper", "footprint", "smoothlod", "filtered")
# The modes that blend each grid instance toward its expected value (the footprint table,
# core/footprint.py; QUALITY_FOOTPRINT in the shader).
FOOTPRINT_QUALITIES = ("footprint", "filtered")
# The modes that blend two LOD levels (QUALITY_SMOOTHLOD in the shader).
SMOOTH_QUALITIES = ("smoothlod", "filtered")


# tau = size * scale^2 / TAU_DIVISOR (eq 10 with the size multiplier; paper: 75000).
TAU_DIVISOR = 75000.0
# The floor of roughnessX/Y in every lobe the sparkle shades with (Ward's, GGX's, the glint
# methods'): 1 / a stays finite. SparkleParams.alphas applies it, in both backends.
ROUGHNESS_MIN = 1.0e-6


def tau_of(scale, size):
    """Squared flake radius in grid-cell units (eq 10 with the size multiplier): the one formula
    the renderer's uniform, the reference and validation share. Float overflow gives inf."""
    return size * (scale * scale) / TAU_DIVISOR


# The largest finite float32: float and color3f inputs are stored as 32-bit floats, so a
# larger value would be written to the layer as inf.
FLOAT32_MAX = 3.4028234663852886e38


@dataclass(frozen=True)
class ParamSpec:
    """One sparkle input: schema name, dataclass field, USD type name and valid range."""

    name: str  # schema short name, e.g. "roughnessX" (attribute inputs:sparkle:roughnessX)
    field: str  # SparkleParams field, e.g. "roughness_x"
    usd_type: str  # "float", "int", "color3f" or "token"
    default: Any
    doc: str
    minimum: float | None = None  # inclusive lower bound
    exclusive_min: bool = False  # True: value must be strictly greater than minimum
    maximum: float | None = None  # inclusive upper bound
    tokens: tuple[str, ...] = ()
    # tokens known only at run time (the method registry, which a plug-in may extend)
    tokens_of: Callable[[], tuple[str, ...]] | None = None
    # what an out-of-range value does to the model (validate says it next to the fix)
    consequence: str = "the model cannot use it"

    @property
    def allowed_tokens(self) -> tuple[str, ...]:
        return self.tokens_of() if self.tokens_of is not None else self.tokens

    @property
    def attr_name(self) -> str:
        return f"inputs:sparkle:{self.name}"

    @property
    def api(self) -> str:
        """The applied API schema that declares this input: SparkleMaterialAPI for the paper's
        inputs, the owning method's API (core/methods.py) for a prefixed one."""
        return methods.api_of_input(self.name)

    def range_text(self) -> str:
        """Human-readable valid range, used in error messages."""
        if self.tokens:
            return "one of " + ", ".join(self.allowed_tokens)
        parts = []
        if self.minimum is not None:
            parts.append(("> " if self.exclusive_min else ">= ") + _fmt(self.minimum))
        if self.maximum is not None:
            parts.append("<= " + _fmt(self.maximum))
        return " and ".join(parts) if parts else "any finite value"

    def check(self, value: Any) -> str | None:
        """Return why `value` is invalid for this input, or None when it is valid."""
        if self.usd_type == "token":
            return (None if value in self.allowed_tokens
                    else f"must be {self.range_text()}, got {value!r}")
        comps = value if self.usd_type == "color3f" else (value,)
        if self.usd_type == "color3f" and len(comps) != 3:
            return f"must have 3 components, got {len(comps)}"
        for c in comps:
            if isinstance(c, bool) or not isinstance(c, (int, float)):
                return f"must be a number, got {c!r}"
            if self.usd_type == "int" and int(c) != c:
                return f"must be an integer, got {c!r}"
            if not math.isfinite(c):
                return f"must be finite, got {c!r}"
            if self.minimum is not None and (c <= self.minimum if self.exclusive_min else c < self.minimum):
                return f"must be {self.range_text()}, got {_fmt(c)}"
            if self.maximum is not None and c > self.maximum:
                return f"must be {self.range_text()}, got {_fmt(c)}"
        return None

    def check_storable(self, value: Any) -> str | None:
        """Why `value` cannot be stored in this input's USD type (None when it can): float and
        color3f inputs are 32-bit, so a magnitude above FLOAT32_MAX would be written as inf.
        (SparkleParams itself accepts float64 values: the reference evaluates them.)"""
        why = self.check(value)
        if why is not None or self.usd_type not in ("float", "color3f"):
            return why
        for c in (value if self.usd_type == "color3f" else (value,)):
            if abs(c) > FLOAT32_MAX:
                return (f"must fit a 32-bit float (magnitude <= {FLOAT32_MAX:.7g}; larger "
                        f"values are stored as inf), got {_fmt(c)}")
        return None


def _fmt(x: float) -> str:
    return f"{x:g}"


PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec("scale", "scale", "float", 75.0,
              "Grid scale p_s (eq 4): flake density relative to the model, in flakes per metre "
              "at LOD level 1. Also sets the flake radius through tau = size * scale^2 / 75000.",
              minimum=0.0, exclusive_min=True,
              consequence="the grid scale p_s sets the flake density and tau: without a positive "
              "scale there is no grid"),
    ParamSpec("viewInfluence", "view_influence", "float", 8.0,
              "View influence p_v (eq 4): how far the remapped view vector moves the grid, "
              "so the sparkle pattern changes as the camera moves.", minimum=0.0,
              consequence="a negative view influence moves the grid against the view"),
    ParamSpec("jitter", "jitter", "float", 100.0,
              "Jitter amount p_n (eq 6): Perlin-noise offset of each cell's flake along (1,1,1). "
              "0 turns the noise off (and leaves the noise code out of the shader).", minimum=0.0,
              consequence="the model's jitter amount p_n is a non-negative noise amplitude"),
    ParamSpec("noiseDensity", "noise_density", "float", 7.5,
              "Noise density p_d (eq 7): frequency of the Perlin noise that jitters the cells.",
              minimum=0.0,
              consequence="the model's noise density p_d is a non-negative frequency"),
    ParamSpec("roughnessX", "roughness_x", "float", 0.5,
              "Ward roughness a_x along the tangent (eq 11): width of the sparkle lobe.",
              minimum=0.0, exclusive_min=True,
              consequence="the Ward lobe divides by the roughness: 0 gives Inf/NaN radiance"),
    ParamSpec("roughnessY", "roughness_y", "float", 0.5,
              "Ward roughness a_y along the bitangent (eq 11).", minimum=0.0, exclusive_min=True,
              consequence="the Ward lobe divides by the roughness: 0 gives Inf/NaN radiance"),
    ParamSpec("specular", "specular", "float", 0.045,
              "Specular coefficient k_s of the Ward term (eq 11).", minimum=0.0,
              consequence="a negative specular coefficient gives negative radiance"),
    ParamSpec("peak", "peak", "float", 20.0,
              "Peak flake intensity (eq 9: the paper's constant 20).", minimum=0.0,
              consequence="a negative peak gives negative radiance"),
    ParamSpec("falloff", "falloff", "float", 1.0,
              "Exponent of the flake profile ((tau - delta)/tau)^falloff: 1 is the paper's cone, "
              "larger values give sharper, pin-point flakes.", minimum=0.0, exclusive_min=True,
              consequence="the flake profile ((tau - delta)/tau)^falloff needs a positive "
              "exponent"),
    ParamSpec("size", "size", "float", 1.0,
              "Flake size multiplier: tau = size * scale^2 / 75000 (eq 10, paper: 1). "
              "tau >= 1 makes every pixel sparkle.", minimum=0.0, exclusive_min=True,
              consequence="tau = size * scale^2 / 75000 must be positive for any flake to exist"),
    ParamSpec("color", "color", "color3f", (1.0, 1.0, 1.0),
              "Sparkle colour (linear RGB), multiplied with the flake intensity.", minimum=0.0,
              consequence="a negative colour gives negative radiance"),
    ParamSpec("intensity", "intensity", "float", 1.0,
              "Overall multiplier of the sparkle radiance.", minimum=0.0,
              consequence="a negative intensity gives negative radiance"),
    ParamSpec("seedCount", "seed_count", "int", 3,
              "Number of random seeds r_s summed (paper: 3). More seeds, denser flakes.",
              minimum=1, maximum=16,
              consequence="the renderer sums 1 to 16 random seeds"),
    ParamSpec("gridCount", "grid_count", "int", 3,
              "Number of grid instances i summed, taken from {0, -1, +1} in that order (paper: 3).",
              minimum=1, maximum=3,
              consequence="the renderer sums 1 to 3 grid instances"),
    ParamSpec("seed", "seed", "int", 0,
              "Material seed for the per-seed vectors r_s = pcg3d(seed, s, 0): two materials "
              "with different seeds get different flake patterns.", minimum=0, maximum=2**31 - 1,
              consequence="the seed feeds a 31-bit hash"),
    ParamSpec("colorVariation", "color_variation", "float", 0.0,
              "Per-flake colour variation in [0, 1]: each flake's colour is mixed towards a "
              "random hue by this amount (0: every flake has `color`, the paper).",
              minimum=0.0, maximum=1.0,
              consequence="the variation mixes towards a random hue by a fraction in [0, 1]"),
    ParamSpec("fadeDistance", "fade_distance", "float", 0.0,
              "Distance fade in metres: flake brightness halves every fadeDistance metres from "
              "the camera, calming distant sparkle. 0 turns the fade off (the paper).",
              minimum=0.0,
              consequence="a negative fade distance brightens flakes with distance"),
    ParamSpec("quality", "quality", "token", "footprint",
              "Quality mode of the multigrid method: paper (the paper's method exactly), "
              "footprint (grid instances whose cells fall below the pixel footprint blend to "
              "their expected value), smoothlod (neighbouring LOD levels blended, no popping) "
              "or filtered (both); footprint, the fallback, has the best error for its frame time "
              "(docs/quality.md).", tokens=QUALITIES,
              consequence="the renderer implements only these multigrid quality modes"),
    ParamSpec("grazingStretch", "grazing_stretch", "token", "on",
              "Eq 8's grazing-angle stretch of the flakes along the view direction: on (the "
              "paper's reading) or off (the authors' HDRP code, where it is off by default).",
              tokens=SWITCHES),
    ParamSpec("deliot:screenSpaceScale", "deliot_screen_space_scale", "float", 1.5,
              "deliot2023 and hybrid: screen-space glint scale s. Grid cells are about s/2 "
              "pixel footprints wide: larger values give larger, sparser glints.",
              minimum=0.0, exclusive_min=True,
              consequence="the Deliot grid cells are s/2 pixel footprints wide: s must be "
              "positive"),
    ParamSpec("deliot:logMicrofacetDensity", "deliot_log_microfacet_density", "float", 10.0,
              "deliot2023 and hybrid: natural log of the microfacet density per square metre "
              "of surface. Low values give few, isolated glints; high values converge to the "
              "smooth GGX lobe (roughnessX, roughnessY).", minimum=0.0, maximum=50.0,
              consequence="the Deliot per-cell log density is clamped to [0, 50] (the paper's "
              "range)"),
    ParamSpec("deliot:microfacetRoughness", "deliot_microfacet_roughness", "float", 0.05,
              "deliot2023 and hybrid: microfacet roughness r_m, the slope-space size of one "
              "glint: small values give glints that flash over a small range of view and light "
              "directions.", minimum=0.001, maximum=1.0,
              consequence="the Deliot slope lattice divides by the microfacet roughness, a "
              "probability factor in (0, 1]"),
    ParamSpec("deliot:densityRandomization", "deliot_density_randomization", "float", 2.0,
              "deliot2023 and hybrid: standard deviation of the per-cell log microfacet "
              "density, breaking up the regularity of the glint pattern.",
              minimum=0.0, maximum=20.0,
              consequence="the spread of the Deliot log density is a non-negative standard "
              "deviation"),
    ParamSpec("hybrid:transitionDistance", "hybrid_transition_distance", "float", 5.0,
              "hybrid: camera distance in metres where the Deliot glints (near) hand over to "
              "the multigrid flakes (far); the blend runs over one octave of distance, from "
              "D/sqrt(2) to D*sqrt(2).", minimum=0.0, exclusive_min=True,
              consequence="the hybrid divides the camera distance by the transition distance"),
    ParamSpec("zirr:microRoughness", "zirr_micro_roughness", "float", 0.1,
              "zirr2016: Beckmann roughness of one microdetail (the small scale of the biscale "
              "NDF): the angular size of each glint. The details' orientations follow "
              "roughnessX, roughnessY; the glints converge to a Beckmann lobe of roughness "
              "sqrt(roughness^2 + microRoughness^2).", minimum=0.001, maximum=1.0,
              consequence="the Zirr glint peak divides by the squared microdetail roughness, a "
              "Beckmann roughness in (0, 1]"),
    ParamSpec("zirr:logMicrodetailDensity", "zirr_log_microdetail_density", "float", 11.0,
              "zirr2016: natural log of the microdetails per square metre of surface. Low "
              "values give few, isolated glints; high values converge to the smooth biscale "
              "lobe.", minimum=0.0, maximum=50.0,
              consequence="the Zirr log microdetail density is a count per m^2 in the range [0, "
              "50]"),
    ParamSpec("zirr:sizeVariation", "zirr_size_variation", "float", 0.0,
              "zirr2016: glint-size variation v, as the authors' code: each patch and "
              "half-vector bin scales its microdetail count by m = 1 + v g / sqrt(2) (g a "
              "normal draw; m <= 0 is folded into (0, 1)), so glints differ in brightness. "
              "0: every glint alike; the authors' default 100 gives their snow look "
              "(usdsparkle author --preset zirr2016-authors).", minimum=0.0, maximum=1.0e4),
    ParamSpec("zirr:dynamicRange", "zirr_dynamic_range", "float", 0.0,
              "zirr2016: cap of a glint's count ratio X / (m N) at dynamicRange x p, dimming "
              "the rarest, brightest glints (the authors' default 5e4). 0: no cap.",
              minimum=0.0),
    ParamSpec("chermain:logMicrofacetDensity", "chermain_log_microfacet_density", "float", 11.0,
              "chermain2020: natural log of the microfacets per square metre of surface; it "
              "picks the level of the multiscale dictionary of 1D slope distributions. High "
              "values converge to the smooth Beckmann lobe (roughnessX, roughnessY).",
              minimum=0.0, maximum=50.0,
              consequence="the Chermain log microfacet density is a count per m^2 in the range "
              "[0, 50]"),
    ParamSpec("chermain:microfacetRelativeArea", "chermain_microfacet_relative_area", "float",
              1.0,
              "chermain2020: fraction of the surface cells that carry glinty microfacets; the "
              "others reflect nothing, so the mean is this fraction of the smooth lobe (the "
              "paper's choice). Small values give sparser glints on a darker surface.",
              minimum=0.0, exclusive_min=True, maximum=1.0,
              consequence="the Chermain relative area of the glinty cells is a fraction in (0, 1]"),
    ParamSpec("chermain:densityRandomization", "chermain_density_randomization", "float", 2.0,
              "chermain2020: standard deviation, in dictionary levels, of the per-cell "
              "randomisation of the microfacet count (the paper's zeta): it mixes cells of "
              "sparse and dense glints.", minimum=0.0, maximum=20.0,
              consequence="the spread of the Chermain dictionary level is a non-negative standard "
              "deviation"),
    ParamSpec("wang:lighting", "wang_lighting", "token", "ward",
              "wang2016: ward (the 2025 paper's baseline: flakes times the Ward term of each "
              "light) or unlit (Wang & Bowles 2016: the sparkle is added whatever the lights, "
              "so it shows in shadow; color x intensity x I_total).", tokens=WANG_LIGHTINGS),
    ParamSpec("space", "space", "token", "object",
              "Sparkle space of the grid lookup: object (flakes stick to the moving prim, "
              "precise far from the origin) or world (the paper's choice).", tokens=SPACES,
              consequence="the renderer knows only these sparkle spaces"),
    ParamSpec("method", "method", "token", methods.PAPER.name,
              "Sparkle method: " + ", ".join(m.summary for m in methods.all_methods()[:-1])
              + " or " + methods.all_methods()[-1].summary + ".", tokens=METHODS,
              tokens_of=methods.names,
              consequence="the renderer implements only these methods"),
)

SPEC_BY_NAME: dict[str, ParamSpec] = {p.name: p for p in PARAMETERS}


def inputs_of_api(api: str) -> tuple[ParamSpec, ...]:
    """The inputs an applied API declares itself (not those of the APIs it includes)."""
    return tuple(spec for spec in PARAMETERS if spec.api == api)


def inputs_of_method(method: methods.Method) -> tuple[ParamSpec, ...]:
    """Every input `method` reads: the paper's and those under its prefixes."""
    return tuple(spec for spec in PARAMETERS if methods.reads_input(method, spec.name))
SPEC_BY_FIELD: dict[str, ParamSpec] = {p.field: p for p in PARAMETERS}


@dataclass(frozen=True)
class SparkleParams:
    """Parameters of one sparkle material, defaults = the paper's Table I and eqs 9-11."""

    scale: float = 75.0
    view_influence: float = 8.0
    jitter: float = 100.0
    noise_density: float = 7.5
    roughness_x: float = 0.5
    roughness_y: float = 0.5
    specular: float = 0.045
    peak: float = 20.0
    falloff: float = 1.0
    size: float = 1.0
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    seed_count: int = 3
    grid_count: int = 3
    seed: int = 0
    color_variation: float = 0.0
    fade_distance: float = 0.0
    quality: str = "footprint"
    grazing_stretch: str = "on"
    deliot_screen_space_scale: float = 1.5
    deliot_log_microfacet_density: float = 10.0
    deliot_microfacet_roughness: float = 0.05
    deliot_density_randomization: float = 2.0
    hybrid_transition_distance: float = 5.0
    zirr_micro_roughness: float = 0.1
    zirr_log_microdetail_density: float = 11.0
    zirr_size_variation: float = 0.0
    zirr_dynamic_range: float = 0.0
    chermain_log_microfacet_density: float = 11.0
    chermain_microfacet_relative_area: float = 1.0
    chermain_density_randomization: float = 2.0
    wang_lighting: str = "ward"
    space: str = "object"
    method: str = methods.PAPER.name

    def __post_init__(self) -> None:
        if not isinstance(self.color, tuple):
            object.__setattr__(self, "color", tuple(float(c) for c in self.color))
        problems = [f"{spec.name}: {why}" for spec in PARAMETERS
                    if (why := spec.check(getattr(self, spec.field))) is not None]
        if problems:
            raise ValueError("invalid sparkle parameters: " + "; ".join(problems))

    @property
    def tau(self) -> float:
        """Squared flake radius in cell units (eq 10 with the size multiplier)."""
        return tau_of(self.scale, self.size)

    @property
    def alphas(self) -> tuple[float, float]:
        """(a_x, a_y): roughnessX and roughnessY at least ROUGHNESS_MIN."""
        return max(float(self.roughness_x), ROUGHNESS_MIN), max(float(self.roughness_y),
                                                                ROUGHNESS_MIN)

    @property
    def env_alpha(self) -> float:
        """The roughness the sparkle reads a textured dome at: its Ward lobe's, sqrt(a_x a_y)."""
        return math.sqrt(self.alphas[0] * self.alphas[1])

    def replace(self, **changes: Any) -> "SparkleParams":
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_schema_dict(self) -> dict[str, Any]:
        """Values keyed by schema short name, as `author --set` and the schema spell them."""
        return {spec.name: getattr(self, spec.field) for spec in PARAMETERS}


# The fallbacks in the table and the dataclass defaults must be the same numbers.
assert all(SPEC_BY_FIELD[f.name].default == f.default for f in dataclasses.fields(SparkleParams)), \
    "PARAMETERS defaults and SparkleParams defaults disagree"
assert [f.name for f in dataclasses.fields(SparkleParams)] == [p.field for p in PARAMETERS]


# A material's sparkle radiance bound (below) above this leaves less than 1e8 of float32
# headroom for the lights' irradiance and the Ward term: the shader's products overflow.
SPARKLE_BOUND_LIMIT = FLOAT32_MAX * 1e-8


def flake_peak_sum(params: SparkleParams, layers: tuple[int, int] | None = None) -> float:
    """peak x grid instances x seeds: what the flake sum I_total scales with (times one
    instance's mean I / peak, its expected value; times 1 + colorVariation, its bound).
    `layers` (grid instances, seeds) are the ones drawn (the method's fixed counts); by
    default the authored."""
    grids, seeds = layers if layers is not None else (params.grid_count, params.seed_count)
    return float(params.peak) * grids * seeds


def flake_sum_bound(params: SparkleParams, layers: tuple[int, int] | None = None) -> float:
    """Largest flake sum I_total: flake_peak_sum x (1 + colorVariation)."""
    return flake_peak_sum(params, layers) * (1.0 + float(params.color_variation))


def sparkle_bound(params: SparkleParams, layers: tuple[int, int] | None = None) -> float:
    """Largest sparkle radiance factor before lighting: flake_sum_bound x max(color) x
    intensity (the shader's u_spBound with the drawn `layers`)."""
    color = max(float(c) for c in params.color) * float(params.intensity)
    return flake_sum_bound(params, layers) * color


def sparkle_overflow(path: str, params: SparkleParams) -> str | None:
    """Why a material's sparkle values overflow float32 in the shader (None when they fit):
    the words the loader warns with, validate reports and render names for a NaN image."""
    bound = sparkle_bound(params)
    if math.isfinite(bound) and bound <= SPARKLE_BOUND_LIMIT:
        return None
    return (f"{path}: sparkle radiance bound peak x gridCount x seedCount x (1 + "
            f"colorVariation) x color x intensity = {bound:.3g} is above "
            f"{SPARKLE_BOUND_LIMIT:.3g}: the shader's float32 products overflow to Inf/NaN. "
            f"Lower inputs:sparkle:intensity (or peak, color)")


def parse_value(spec: ParamSpec, text: str) -> Any:
    """Parse a command-line value (`80`, `0.3`, `1,0.9,0.8`, `world`) for one input.

    Raises ValueError with a message that names the input and its valid range.
    """
    text = text.strip()
    try:
        if spec.usd_type == "token":
            value: Any = text
        elif spec.usd_type == "color3f":
            value = tuple(float(c) for c in text.split(","))
        elif spec.usd_type == "int":
            value = int(text, 10)
        else:
            value = float(text)
    except ValueError:
        kind = {"color3f": "three comma-separated numbers", "int": "an integer",
                "float": "a number"}[spec.usd_type]
        raise ValueError(f"{spec.name}={text!r} does not parse: expected {kind}") from None
    why = spec.check_storable(value)
    if why is not None:
        raise ValueError(f"{spec.name}={text!r} is out of range: {why}")
    return value
