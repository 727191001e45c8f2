"""UsdRender: what a RenderSettings prim asks of `usdsparkle render`.

A RenderSettings prim (named by `--settings PRIM`, else the stage's `renderSettingsPrimPath`
metadata) gives the resolution, the pixel aspect ratio, the camera and its RenderProducts.
Every product is written: its `productName` is the output path pattern (usdrecord `#`
placeholders allowed, relative to the working directory) and its `orderedVars` RenderVars are
the AOVs, matched by `sourceName` (then by the RenderVar's prim name) against the renderer's
four: beauty (`color`, `Ci`, `C.*`, `rgba`), sparkle, normal (`N`) and depth (`z`). A value
authored on a product overrides the settings' own (UsdRender's SettingsBase rule); options on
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
class ProductData:
    """One RenderProduct with the settings' values it inherits or overrides (None: authored
    on neither)."""

    path: str | None             # the RenderProduct prim (None: the settings have none)
    output: str | None = None    # productName
    aovs: tuple[str, ...] | None = None
    resolution: tuple[int, int] | None = None
    pixel_aspect: float | None = None
    camera: str | None = None


@dataclass(frozen=True)
class RenderSettingsData:
    """One RenderSettings prim: its products (one without a path when it has none)."""

    prim: str
    products: tuple[ProductData, ...]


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
    values = _base_values(settings, where)
    products = []
    for target in settings.GetProductsRel().GetForwardedTargets():
        product_prim = stage.GetPrimAtPath(target)
        if not product_prim or not product_prim.IsA(UsdRender.Product):
            raise RenderSettingsError(f"{where}.products: {target} is not a RenderProduct prim")
        product = UsdRender.Product(product_prim)
        merged = dict(values)
        merged.update(_base_values(product, f"{source}: {target}", authored_only=True))
        name = product.GetProductNameAttr().Get()
        products.append(ProductData(path=str(target), output=str(name) if name else None,
                                    aovs=_aovs(stage, product, source), **merged))
    outputs = [p.output for p in products if p.output]
    if len(set(outputs)) != len(outputs):
        raise RenderSettingsError(f"{where}.products: two RenderProducts have the same "
                                  "productName; each needs its own file")
    return RenderSettingsData(prim=prim_path,
                              products=tuple(products) or (ProductData(path=None, **values),))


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
