"""`usdsparkle author`: create or edit a sparkle material in a USD layer."""
from __future__ import annotations

from pathlib import Path

import click
from pxr import Sdf, Usd, UsdGeom, UsdShade

from usdsparkle.atomic import editable_layer_problem, save_layer_atomically
from usdsparkle.framespec import time_code_problem
from usdsparkle.core import methods
from usdsparkle.material import apply_sparkle
from usdsparkle.plugin import SCHEMA_NAME
from usdsparkle.core.params import PARAMETERS, SPEC_BY_NAME, parse_value

from .errors import InputError, open_usd
from .outputs import ensure_parent


def _parse_sets(pairs: tuple[str, ...]) -> dict:
    values = {}
    for pair in pairs:
        name, sep, text = pair.partition("=")
        if not sep:
            raise InputError(f"--set {pair!r}: expected NAME=VALUE, e.g. scale=80")
        spec = SPEC_BY_NAME.get(name.strip())
        if spec is None:
            raise InputError(f"--set {pair!r}: unknown sparkle input {name.strip()!r}; known: "
                             + ", ".join(p.name for p in PARAMETERS))
        try:
            values[spec.name] = parse_value(spec, text)
        except ValueError as exc:
            raise InputError(f"--set {pair!r}: {exc}") from None
    return values


def _open_stage(file: Path, create: bool) -> Usd.Stage:
    problem = editable_layer_problem(file)
    if problem:
        raise InputError(f"{file}: {problem}")
    if not file.exists():
        if not create:
            raise InputError(f"{file}: no such file (pass --create to make a new layer)")
        layer = Sdf.Layer.CreateAnonymous(file.suffix)
        stage = Usd.Stage.Open(layer)
        UsdGeom.SetStageMetersPerUnit(stage, UsdGeom.LinearUnits.meters)
        UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
        return stage
    return open_usd(file)


def _edit_layer(stage: Usd.Stage, file: Path, layer_arg: str | None) -> Sdf.Layer:
    if layer_arg is None:
        return stage.GetRootLayer()
    wanted = Path(layer_arg)
    for layer in stage.GetLayerStack(includeSessionLayers=False):
        if layer.realPath and (Path(layer.realPath).resolve() == wanted.resolve()
                               or Path(layer.realPath).resolve() == (file.parent / wanted).resolve()):
            return layer
    raise InputError(f"--layer {layer_arg}: not in the layer stack of {file} "
                     "(give the path of the root layer or one of its sublayers)")


_MAX_LISTED = 10


def _shades_gprims(prim: Usd.Prim) -> bool:
    """True when `prim` is a gprim or has gprims below it (what a binding can shade)."""
    return any(p.IsA(UsdGeom.Gprim) for p in Usd.PrimRange(
        prim, Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)))


def _shadowed_below(target: Usd.Prim, material: UsdShade.Material) -> list[tuple[str, str]]:
    """(gprim, the material it resolves to) for the gprims at or below `target` that do not
    resolve to `material` after the binding: a binding nearer to them (or a stronger one)
    wins, so `--bind` on an ancestor does not reach them."""
    found = []
    for prim in Usd.PrimRange(target, Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)):
        if not prim.IsA(UsdGeom.Gprim):
            continue
        bound, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
        if not bound or bound.GetPath() != material.GetPath():
            found.append((str(prim.GetPath()), str(bound.GetPath()) if bound else "unbound"))
    return found


@click.command("author")
@click.argument("file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--material", "material_path", required=True, metavar="PRIM",
              help="Material prim path, e.g. /Looks/Glitter.")
@click.option("--create", is_flag=True,
              help="Create the file and/or the Material prim when they do not exist.")
@click.option("--bind", "bind_paths", multiple=True, metavar="GPRIM",
              help="Bind the material to this prim (repeatable).")
@click.option("--preset", "preset", metavar="NAME",
              help="Start from a named set of inputs (usdsparkle/presets.py, e.g. "
                   "deliot2023-authors); --set values override it.")
@click.option("--set", "sets", multiple=True, metavar="NAME=VALUE",
              help="Set a sparkle input by its schema name, e.g. scale=80, color=1,0.9,0.8 (repeatable).")
@click.option("--layer", "layer_arg", metavar="LAYER",
              help="Write into this sublayer of FILE's layer stack instead of the root layer.")
@click.option("--time", "time", type=float, default=None,
              help="Author the --set values as time samples at this time code.")
@click.option("--mkdir", is_flag=True, help="With --create: create FILE's folder when missing.")
def author(file: Path, material_path: str, create: bool, bind_paths: tuple[str, ...],
           sets: tuple[str, ...], layer_arg: str | None, time: float | None,
           preset: str | None = None, mkdir: bool = False) -> None:
    """Create or edit a sparkle material in FILE (its root layer, or --layer).

    Every value is checked before anything is written; a refused edit leaves the file
    byte-for-byte unchanged. The layer is written atomically (temporary file, then rename).
    """
    values = {}
    if preset is not None:
        from usdsparkle.presets import PRESETS, preset_values
        if preset not in PRESETS:
            raise InputError(f"--preset {preset!r}: unknown preset; known: {', '.join(PRESETS)}")
        values = preset_values(preset)
    values.update(_parse_sets(sets))
    problem = None if time is None else time_code_problem(time)
    if problem:
        raise InputError(f"--time {time:g}: {problem}")
    if not Sdf.Path.IsValidPathString(material_path) or not Sdf.Path(material_path).IsAbsolutePath():
        raise InputError(f"--material {material_path!r}: not an absolute prim path")
    stage = _open_stage(file, create)
    layer = _edit_layer(stage, file, layer_arg)
    stage.SetEditTarget(Usd.EditTarget(layer))

    prim = stage.GetPrimAtPath(material_path)
    if not prim:
        if not create:
            raise InputError(f"{file}: no prim {material_path} (pass --create to define a Material)")
        prim = UsdShade.Material.Define(stage, material_path).GetPrim()
    elif not prim.IsA(UsdShade.Material):
        raise InputError(f"{file}: {material_path} is a {prim.GetTypeName() or 'typeless prim'}, "
                         "not a Material; SparkleMaterialAPI applies only to Materials")

    targets = []
    for path in bind_paths:
        if not Sdf.Path.IsValidPathString(path):
            raise InputError(f"--bind {path!r}: not a prim path")
        gprim = stage.GetPrimAtPath(path)
        if not gprim:
            raise InputError(f"{file}: --bind {path}: no such prim")
        if not gprim.IsA(UsdGeom.Imageable):
            raise InputError(f"{file}: --bind {path}: a {gprim.GetTypeName() or 'typeless prim'} "
                             "cannot carry a material binding")
        if not _shades_gprims(gprim):
            raise InputError(f"{file}: --bind {path}: a {gprim.GetTypeName() or 'typeless prim'} "
                             "with no gprim (Mesh, Sphere, ...) at or below it: nothing would "
                             "be shaded by the material; bind a gprim or an ancestor of gprims")
        targets.append(gprim)

    try:
        material = apply_sparkle(prim, values, time)
    except ValueError as exc:
        raise InputError(f"{file}: {exc}; nothing was written") from None
    replaced = sorted({str(m.GetPath()) for m in (
        UsdShade.MaterialBindingAPI(g).ComputeBoundMaterial()[0] for g in targets)
        if m and m.GetPath() != material.GetPath()})
    for gprim in targets:
        UsdShade.MaterialBindingAPI.Apply(gprim).Bind(material)
    shadowed = {str(g.GetPath()): _shadowed_below(g, material) for g in targets}

    if not file.exists():
        ensure_parent(file, "FILE", mkdir)

    if file.exists():
        save_layer_atomically(layer)
    else:
        from usdsparkle.atomic import atomic_path
        with atomic_path(file) as tmp:
            if not layer.Export(str(tmp)):
                raise InputError(f"{file}: could not write")
    for target, below in shadowed.items():
        if below:
            listing = ", ".join(f"{p} ({m})" for p, m in below[:_MAX_LISTED])
            more = f" and {len(below) - _MAX_LISTED} more" if len(below) > _MAX_LISTED else ""
            click.echo(f"warning: --bind {target}: {len(below)} gprim(s) below keep their own "
                       f"binding and do not get {material_path}: {listing}{more}", err=True)
    if targets and not any(o.HasConnectedSource() for o in material.GetSurfaceOutputs()):
        # the renderer's and validate's words (scene/materials.py, RenderReadiness)
        instead = f", instead of {', '.join(replaced)}" if replaced else ""
        click.echo(f"warning: {material_path}: material has no surface shader; the bound "
                   f"gprims are drawn with displayColor under the sparkle{instead} (connect "
                   f"outputs:surface to a UsdPreviewSurface for a look)", err=True)
    what = ", ".join(f"{k}={v}" for k, v in values.items()) or "fallbacks"
    ours = {SCHEMA_NAME, *(m.api for m in methods.method_apis())}
    apis = ", ".join(a for a in material.GetPrim().GetAppliedSchemas() if a in ours)
    click.echo(f"{file}: {material_path} has {apis} ({what})"
               + (f", bound to {', '.join(bind_paths)}" if bind_paths else ""))
