"""UsdLux lights -> LightData in world space and metres.

Le = intensity x 2^exposure x color (x UsdLux.BlackbodyTemperatureAsRgb(colorTemperature) when enabled). With
`normalize` on, Le is divided by the light's world-space emitting area (sphere 4 pi r^2,
rect w h, disk pi r^2, cylinder 2 pi r l); a normalized DistantLight is divided by its solid
angle 2 pi (1 - cos(angle / 2)) so that its irradiance equals the intensity (UsdLux treats a
normalized distant light's intensity as illuminance).

`range` (metres) is the distance beyond which the light's irradiance, by the docs/model.md
formulas and its brightest channel, is below RANGE_IRRADIANCE, i.e. one thousandth of the
irradiance (1) that the default camera light gives the scene. Distant and dome lights
have an infinite range.
"""
from __future__ import annotations

import math

import numpy as np
from pxr import Sdf, Usd, UsdLux

from ..core.lights import distant_solid_angle
from .types import LightData

RANGE_IRRADIANCE = 1e-3
DEFAULT_LIGHT_PATH = "<default camera light>"


def light_kind_of(prim: Usd.Prim) -> str | None:
    """The UsdLux light type name of `prim` (None when it is not a light)."""
    if prim.GetTypeName() in ("SphereLight", "DistantLight", "RectLight", "DiskLight",
                              "DomeLight", "DomeLight_1", "CylinderLight", "GeometryLight",
                              "PortalLight", "PluginLight"):
        return prim.GetTypeName()
    return "LightAPI" if prim.HasAPI(UsdLux.LightAPI) else None


def _axis_lengths(m: np.ndarray) -> np.ndarray:
    return np.linalg.norm(m[:3, :3], axis=0)


def _unit(v: np.ndarray) -> tuple[float, float, float]:
    n = float(np.linalg.norm(v))
    return tuple(float(c) for c in (v / n if n > 0 else np.array([0.0, 0.0, -1.0])))


FLOAT32_MAX = 3.4028234663852886e38  # the renderer's radiance is float32


def exp2(stops: float) -> float:
    """2^stops without Python's OverflowError: inf above 2^1023, nan for nan."""
    if stops != stops:
        return math.nan
    if stops > 1023.0:
        return math.inf
    return 2.0 ** max(stops, -1100.0)


def emission_problem(path: str, light: UsdLux.LightAPI, tc: Usd.TimeCode, le: np.ndarray
                     ) -> str | None:
    """Why a light's emission cannot be drawn (None when it can): intensity x 2^exposure x
    color must be a finite float32, and not negative. An infinite or overflowing light turns every
    pixel it reaches into Inf or NaN; the loader warns with these words, validate reports
    them, and render refuses to write the image."""
    finite = np.isfinite(le).all() and float(np.max(np.abs(le))) <= FLOAT32_MAX
    if finite and not (le < 0).any():
        return None
    when = "" if tc.IsDefault() else f" at time {tc.GetValue():g}"
    intensity = light.GetIntensityAttr().Get(tc)
    exposure = light.GetExposureAttr().Get(tc)
    color = tuple(light.GetColorAttr().Get(tc) or ())
    emission = (f"{path}: emission inputs:intensity {float(intensity):g} x 2^inputs:exposure "
                f"{float(exposure):g} x inputs:color {tuple(float(c) for c in color)}{when} is ")
    if finite:
        return (emission + "negative: the light subtracts radiance and darkens what it "
                "reaches below black. Fix inputs:intensity or inputs:color")
    return (emission + f"not a finite 32-bit float (largest component "
            f"{float(np.max(np.abs(le))):g}): every pixel this light reaches becomes Inf or "
            f"NaN. Fix inputs:intensity or inputs:exposure")


# The size inputs of each light kind: each must be a finite number >= 0 (a light with a NaN,
# infinite or negative size has no area to emit from, or an infinite one).
SIZE_INPUTS = {
    "SphereLight": ("inputs:radius",),
    "DiskLight": ("inputs:radius",),
    "RectLight": ("inputs:width", "inputs:height"),
    "CylinderLight": ("inputs:length", "inputs:radius"),
    "DistantLight": ("inputs:angle",),
}
# UsdLux's blackbody table covers 1000-10000 K and clamps outside it.
COLOR_TEMPERATURE_RANGE = (1000.0, 10000.0)


def light_input_problems(kind: str, prim: Usd.Prim, world: np.ndarray, tc: Usd.TimeCode
                         ) -> tuple[list[str], list[str]]:
    """(why the light cannot be drawn, what is repaired) from its size, exposure, colour
    temperature and transform at `tc`, each message naming prim.attribute and time: sizes
    must be finite and >= 0, the exposure not -inf (+inf and NaN make the emission non-finite,
    which `emission_problem` reports), an enabled colorTemperature finite (UsdLux's table
    crashes on NaN) and within COLOR_TEMPERATURE_RANGE (else clamped), the transform finite.
    The loader skips a light with a problem of the first kind; render warns and validate
    reports, in these words."""
    path = str(prim.GetPath())
    when = "" if tc.IsDefault() else f" at time {tc.GetValue():g}"
    refused, repaired = [], []

    def value_of(name: str):
        attr = prim.GetAttribute(name)
        value = attr.Get(tc) if attr else None
        if value is None:  # unauthored: the schema's fallback
            value = prim.GetPrimDefinition().GetAttributeFallbackValue(name)
        return value

    for name in SIZE_INPUTS.get(kind, ()):
        value = value_of(name)
        try:
            number = float(value)
        except (TypeError, ValueError):
            refused.append(f"{path}.{name}: {value!r}{when} is not a number; light skipped")
            continue
        if not math.isfinite(number) or number < 0.0:
            why = "negative" if number < 0.0 else "not finite"
            refused.append(f"{path}.{name}: {number:g}{when} is {why}: a {kind}'s "
                           f"{name.split(':')[-1]} must be a finite number >= 0; light skipped")
    exposure = value_of("inputs:exposure")
    if exposure is not None and float(exposure) == -math.inf:
        refused.append(f"{path}.inputs:exposure: -inf{when} is not a finite number of stops "
                       f"(2^-inf = 0: the light emits nothing); light skipped")
    if value_of("inputs:enableColorTemperature"):
        kelvin = float(value_of("inputs:colorTemperature"))
        low, high = COLOR_TEMPERATURE_RANGE
        if not math.isfinite(kelvin):
            refused.append(f"{path}.inputs:colorTemperature: {kelvin:g}{when} is not finite: "
                           f"a colour temperature is {low:g}-{high:g} K; light skipped")
        elif not low <= kelvin <= high:
            repaired.append(f"{path}.inputs:colorTemperature: {kelvin:g}{when} is outside "
                            f"UsdLux's {low:g}-{high:g} K; clamped to "
                            f"{min(max(kelvin, low), high):g} K")
    if not np.isfinite(world).all():
        refused.append(f"{path}: the light's world transform{when} is not finite; "
                       f"light skipped")
    return refused, repaired


def _emission(light: UsdLux.LightAPI, tc: Usd.TimeCode) -> np.ndarray:
    intensity = float(light.GetIntensityAttr().Get(tc))
    exposure = float(light.GetExposureAttr().Get(tc))
    rgb = np.asarray(light.GetColorAttr().Get(tc), dtype=np.float64)
    with np.errstate(all="ignore"):  # inf x 0 and overflows: emission_problem reports them
        le = intensity * exp2(exposure) * rgb
    if light.GetEnableColorTemperatureAttr().Get(tc):
        # UsdLux's own blackbody table, the colour Storm and usdview use (its blue is 0 at
        # 1000 K: inf x 0 is NaN, which emission_problem reports).
        with np.errstate(all="ignore"):
            le = le * np.asarray(UsdLux.BlackbodyTemperatureAsRgb(
                float(light.GetColorTemperatureAttr().Get(tc))))
    return le


def _range(le: np.ndarray, area: float) -> float:
    """Distance where Le * A / d^2 (the far-field irradiance of docs/model.md) drops below the
    threshold."""
    peak = float(np.max(le))
    if peak <= 0.0 or area <= 0.0:
        return 0.0
    return math.sqrt(peak * area / RANGE_IRRADIANCE)


def read_light(prim: Usd.Prim, world: np.ndarray, tc: Usd.TimeCode, mpu: float
               ) -> tuple[LightData | None, list[str]]:
    """One light at `tc`; `world` is its column-vector local-to-world matrix in metres."""
    kind = light_kind_of(prim)
    path = str(prim.GetPath())
    warnings: list[str] = []
    if kind in (None, "GeometryLight", "PortalLight", "PluginLight", "LightAPI"):
        return None, [f"{path}: {kind or prim.GetTypeName()} lights are not supported; skipped"]
    refused, warnings = light_input_problems(kind, prim, world, tc)
    if refused:
        return None, refused + warnings
    light = UsdLux.LightAPI(prim)
    le = _emission(light, tc)
    problem = emission_problem(path, light, tc, le)
    if problem is not None:
        warnings.append(problem)
    normalize = bool(light.GetNormalizeAttr().Get(tc))
    scale = _axis_lengths(world)
    position = tuple(float(c) for c in world[:3, 3])
    direction = _unit(-world[:3, 2])
    data = dict(prim_path=path, position=position, direction=direction)
    if kind == "SphereLight":
        schema = UsdLux.SphereLight(prim)
        radius = float(schema.GetRadiusAttr().Get(tc)) * mpu * float(np.cbrt(np.prod(scale)))
        area = 4.0 * math.pi * radius ** 2
        point = bool(schema.GetTreatAsPointAttr().Get(tc)) or radius <= 0.0
        if radius <= 0.0:
            warnings.append(f"{path}: SphereLight with zero radius emits no light (UsdLux "
                            f"intensity is radiance); give it a radius")
        if normalize and area > 0:
            le = le / area
        out = LightData(kind="point" if point else "sphere", radiance=_rgb(le), radius=radius,
                        range=max(radius, _range(le, math.pi * radius ** 2)), **data)
    elif kind == "DistantLight":
        angle = float(UsdLux.DistantLight(prim).GetAngleAttr().Get(tc))
        solid = distant_solid_angle(angle)
        if normalize and solid > 0:
            le = le / solid
        out = LightData(kind="distant", radiance=_rgb(le), angle=angle, **data)
    elif kind == "RectLight":
        schema = UsdLux.RectLight(prim)
        width = float(schema.GetWidthAttr().Get(tc)) * mpu * scale[0]
        height = float(schema.GetHeightAttr().Get(tc)) * mpu * scale[1]
        area = width * height
        if normalize and area > 0:
            le = le / area
        if schema.GetTextureFileAttr().Get(tc):
            warnings.append(f"{path}: RectLight texture ignored (uniform emission used)")
        out = LightData(kind="rect", radiance=_rgb(le), width=width, height=height,
                        axis_u=_unit(world[:3, 0]), axis_v=_unit(world[:3, 1]),
                        range=_range(le, area), **data)
    elif kind == "DiskLight":
        radius = float(UsdLux.DiskLight(prim).GetRadiusAttr().Get(tc)) * mpu * float(
            np.sqrt(scale[0] * scale[1]))
        area = math.pi * radius ** 2
        if normalize and area > 0:
            le = le / area
        out = LightData(kind="disk", radiance=_rgb(le), radius=radius,
                        axis_u=_unit(world[:3, 0]), axis_v=_unit(world[:3, 1]),
                        range=_range(le, area), **data)
    elif kind == "CylinderLight":
        schema = UsdLux.CylinderLight(prim)
        length = float(schema.GetLengthAttr().Get(tc)) * mpu * scale[0]
        radius = float(schema.GetRadiusAttr().Get(tc)) * mpu * float(np.sqrt(scale[1] * scale[2]))
        area = 2.0 * math.pi * radius * length
        if normalize and area > 0:
            le = le / area
        # A sphere with the cylinder's broadside projected area 2 r l.
        equivalent = math.sqrt(2.0 * radius * length / math.pi)
        warnings.append(f"{path}: CylinderLight approximated by a sphere light of radius "
                        f"{equivalent:.4g} m at its centre")
        out = LightData(kind="sphere", radiance=_rgb(le), radius=equivalent,
                        range=max(equivalent, _range(le, 2.0 * radius * length)), **data)
    else:  # DomeLight, DomeLight_1
        texture_file = _dome_texture(prim, path, tc, warnings, le)
        frame = dome_frame(prim, world, tc)
        out = LightData(kind="dome", radiance=_rgb(le), texture_file=texture_file,
                        prim_path=path, position=position,
                        direction=_unit(-frame[:, 2]), axis_u=_unit(frame[:, 0]),
                        axis_v=_unit(frame[:, 1]))
    return out, warnings


# Rotation from a DomeLight_1's pole axis to its prim's frame: "Z" turns the dome's +Y pole
# onto +Z (a +90 degree turn about X); "Y" is the identity. "scene" follows the stage's up axis.
_POLE_Z = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def dome_frame(prim: Usd.Prim, world: np.ndarray, tc: Usd.TimeCode) -> np.ndarray:
    """(3, 3) world-from-dome rotation, columns = the dome's X, Y (its pole) and Z axes in
    world space: the prim's rotation (scale and shear removed) after DomeLight_1's pole axis.
    The latlong texture is laid out in this frame (scene/environment.py)."""
    m = np.asarray(world, dtype=np.float64)[:3, :3]
    try:
        u, _, vt = np.linalg.svd(m)
        rotation = u @ vt
        if np.linalg.det(rotation) < 0:  # a mirroring transform: keep a proper rotation
            rotation = u @ np.diag([1.0, 1.0, -1.0]) @ vt
    except np.linalg.LinAlgError:
        rotation = np.eye(3)
    if not np.all(np.isfinite(rotation)):
        rotation = np.eye(3)
    if prim.GetTypeName() == "DomeLight_1":
        pole_attr = prim.GetAttribute("poleAxis")
        pole = str(pole_attr.Get(tc)) if pole_attr and pole_attr.HasValue() else "scene"
        if pole == "scene":
            from pxr import UsdGeom
            pole = str(UsdGeom.GetStageUpAxis(prim.GetStage()))
        if pole == "Z":
            rotation = rotation @ _POLE_Z
    return rotation


DOME_TEXTURE_FORMATS = ("automatic", "latlong")


def _dome_texture(prim: Usd.Prim, path: str, tc: Usd.TimeCode, warnings: list[str],
                  le: np.ndarray) -> str | None:
    """The resolved latlong texture of a dome (None: a uniform dome), with a warning for a
    texture that is missing, unreadable, not 2:1, in a format the renderer does not draw, or
    so bright that with the dome's emission it overflows the renderer's 32-bit floats."""
    from .environment import latlong_peak, latlong_problem
    texture_attr = prim.GetAttribute("inputs:texture:file")
    texture = texture_attr.Get(tc) if texture_attr else None
    if not (isinstance(texture, Sdf.AssetPath) and texture.path):
        return None
    resolved = texture.resolvedPath or None
    if resolved is None:
        warnings.append(f"{path}.inputs:texture:file: @{texture.path}@ not found; "
                        f"uniform dome used")
        return None
    format_attr = prim.GetAttribute("inputs:texture:format")
    fmt = str(format_attr.Get(tc)) if format_attr and format_attr.HasValue() else "automatic"
    if fmt not in DOME_TEXTURE_FORMATS:
        warnings.append(f"{path}.inputs:texture:format: {fmt!r} is not drawn (only latlong "
                        f"and automatic); uniform dome used")
        return None
    problem = latlong_problem(resolved)
    if problem is not None:
        warnings.append(f"{path}.inputs:texture:file: {problem}; uniform dome used")
        return None
    with np.errstate(all="ignore"):
        peak = latlong_peak(resolved) * float(np.max(np.abs(le))) if np.all(np.isfinite(le)) \
            else 0.0
    if not peak <= FLOAT32_MAX * 1e-6:  # (headroom for the BRDF, the sparkle, the sums)
        warnings.append(f"{path}.inputs:texture:file: its brightest texel "
                        f"({latlong_peak(resolved):g}) x the dome's emission is {peak:g}, "
                        f"beyond what 32-bit floats hold: every pixel it lights would be Inf; "
                        f"uniform dome used. Fix inputs:intensity or the image")
        return None
    return resolved


def _rgb(le: np.ndarray) -> tuple[float, float, float]:
    return tuple(float(c) for c in le)


def default_camera_light(camera_to_world: np.ndarray) -> LightData:
    """The light used when the stage has none (docs/model.md): a headlight, as usdview's and
    usdrecord's camera light, i.e. a distant light along the camera's viewing axis (its local
    -Z) with unit irradiance E = 1 on a plane facing it, whatever the stage's units, the
    camera's distance or the scene's size."""
    forward = -np.asarray(camera_to_world, dtype=np.float64)[:3, 2]
    return LightData(prim_path=DEFAULT_LIGHT_PATH, kind="distant", radiance=(1.0, 1.0, 1.0),
                     position=tuple(float(c) for c in np.asarray(camera_to_world)[:3, 3]),
                     direction=_unit(forward), angle=0.0)
