"""UsdRender: what a RenderSettings prim asks of `usdsparkle render`.

A RenderSettings prim (named by `--settings PRIM`, else the stage's `renderSettingsPrimPath`
metadata) gives the resolution, the pixel aspect ratio, the camera and its RenderProducts. The
renderer writes one product: its `productName` is the output path pattern (usdrecord `#`
placeholders allowed, relative to the working directory) and its `orderedVars` RenderVars are
the AOVs, matched by `sourceName` (then by the RenderVar's prim name) against the renderer's
four: beauty (`color`, `Ci`, `C.*`, `rgba`), sparkle, normal (`N`) and depth (`z`). A value
authored on the product overrides the settings' own (UsdRender's SettingsBase rule); options on
the command line override both.
"""
from __future__ import annotations

from dataclasses import dataclass

from pxr import Sdf, Usd, UsdRender

# RenderVar sourceName (lower case) -> the renderer's AOV.
SOURCE_NAMES = {
    "beauty": "beauty", "color": "beauty", "ci": "beauty", "c.*": "beauty", "rgba": "beauty",
    "rgb": "beauty",
    "sparkle": "sparkle",
    "normal": "normal", "n": "normal", "normals": "normal",
    "depth": "depth", "z": "depth", "camera depth": "depth", "distance": "depth",
}


class RenderSettingsError(ValueError):
    """A RenderSettings prim, product or var that cannot be rendered as asked (exit 2); the
    message names the file, prim and attribute."""


@dataclass(frozen=True)
class RenderSettingsData:
    """The values read from one RenderSettings prim and its product (None: not authored)."""

    prim: str
    resolution: tuple[int, int] | None = None
    pixel_aspect: float | None = None
    camera: str | None = None
    product: str | None = None
    output: str | None = None
    aovs: tuple[str, ...] | None = None


def settings_prim_path(stage: Usd.Stage, requested: str | None) -> str | None:
    """The RenderSettings prim to use: `requested`, else the stage's renderSettingsPrimPath
    metadata, else None."""
    if requested:
        return requested
    path = stage.GetMetadata("renderSettingsPrimPath") if stage.HasAuthoredMetadata(
        "renderSettingsPrimPath") else ""
    return path or None


def read_render_settings(stage: Usd.Stage, prim_path: str, source: str) -> RenderSettingsData:
    """Read the RenderSettings prim at `prim_path` of `stage` (opened from `source`)."""
    where = f"{source}: {prim_path}"
    if not Sdf.Path.IsValidPathString(prim_path) or not Sdf.Path(prim_path).IsAbsolutePath():
        raise RenderSettingsError(f"{source}: --settings {prim_path!r} is not an absolute prim "
                                  "path (e.g. /Render/Settings)")
    prim = stage.GetPrimAtPath(prim_path)
    if not prim or not prim.IsA(UsdRender.Settings):
        kinds = [str(p.GetPath()) for p in stage.Traverse() if p.IsA(UsdRender.Settings)]
        found = f"; RenderSettings prims on the stage: {', '.join(kinds)}" if kinds else \
            "; the stage has no RenderSettings prim"
        what = "no such prim" if not prim else f"a {prim.GetTypeName() or 'typeless'} prim, " \
                                               "not RenderSettings"
        raise RenderSettingsError(f"{where}: {what}{found}")
    settings = UsdRender.Settings(prim)
    products = settings.GetProductsRel().GetForwardedTargets()
    if len(products) > 1:
        raise RenderSettingsError(
            f"{where}.products: {len(products)} RenderProducts "
            f"({', '.join(map(str, products))}); usdsparkle render writes one product per run: "
            "point a RenderSettings prim at the one to render")
    values = _base_values(settings, where)
    product_path = output = aovs = None
    if products:
        product_path = str(products[0])
        product_prim = stage.GetPrimAtPath(products[0])
        if not product_prim or not product_prim.IsA(UsdRender.Product):
            raise RenderSettingsError(f"{where}.products: {product_path} is not a "
                                      "RenderProduct prim")
        product = UsdRender.Product(product_prim)
        values.update(_base_values(product, f"{source}: {product_path}", authored_only=True))
        name = product.GetProductNameAttr().Get()
        output = str(name) if name else None
        aovs = _aovs(stage, product, source)
    return RenderSettingsData(prim=prim_path, product=product_path, output=output, aovs=aovs,
                              **values)


def _base_values(base: UsdRender.SettingsBase, where: str, authored_only: bool = False) -> dict:
    """resolution, pixel_aspect, camera of a RenderSettings or RenderProduct prim (only the
    authored ones for a product, which override the settings')."""
    out: dict = {}
    res_attr = base.GetResolutionAttr()
    if res_attr.HasAuthoredValue() or (not authored_only and res_attr.Get() is not None):
        res = res_attr.Get()
        if res is None or len(res) != 2 or res[0] < 1 or res[1] < 1:
            raise RenderSettingsError(f"{where}.resolution: {res} is not a positive size")
        out["resolution"] = (int(res[0]), int(res[1]))
    aspect_attr = base.GetPixelAspectRatioAttr()
    if aspect_attr.HasAuthoredValue() or (not authored_only and aspect_attr.Get() is not None):
        aspect = aspect_attr.Get()
        if aspect is None or not (aspect > 0 and aspect < 1e3):
            raise RenderSettingsError(f"{where}.pixelAspectRatio: {aspect} is not a positive "
                                      "ratio")
        out["pixel_aspect"] = float(aspect)
    cameras = base.GetCameraRel().GetForwardedTargets()
    if cameras:
        out["camera"] = str(cameras[0])
    return out


def _aovs(stage: Usd.Stage, product: UsdRender.Product, source: str) -> tuple[str, ...] | None:
    """The AOVs of the product's orderedVars, in order, each once."""
    where = f"{source}: {product.GetPath()}"
    aovs: list[str] = []
    for var_path in product.GetOrderedVarsRel().GetForwardedTargets():
        prim = stage.GetPrimAtPath(var_path)
        if not prim or not prim.IsA(UsdRender.Var):
            raise RenderSettingsError(f"{where}.orderedVars: {var_path} is not a RenderVar prim")
        name = str(UsdRender.Var(prim).GetSourceNameAttr().Get() or "")
        aov = SOURCE_NAMES.get(name.strip().lower()) or SOURCE_NAMES.get(prim.GetName().lower())
        if aov is None:
            raise RenderSettingsError(
                f"{source}: {var_path}.sourceName: {name!r} is not an "
                "output of this renderer (beauty: color/Ci/C.*, sparkle, normal: N, depth: z)")
        if aov not in aovs:
            aovs.append(aov)
    return tuple(aovs) or None
