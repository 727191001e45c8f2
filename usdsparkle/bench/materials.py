"""Many materials: a generated stage of N sparkle materials against the same stage with one.

`material_grid_stage(count, distinct)` builds, in memory, `count` quads on a grid under one
sphere light, each bound to its own Material with SparkleMaterialAPI (distinct scale, hence
flake size and expected-value table, seed, colour and intensity), or all bound to a single
Material. The distinct materials' variant keys differ only in the expected-value series'
harmonic count (3 where a scale's layers are smooth, else 6; core/footprint.py), so the
renderer compiles one program per count present (two here) and sets only the materials'
uniforms.

`materials_study` times the two stages interleaved, with the shader compile time apart: the
first (cold) frame of each, with every per-material table cache emptied before it, and then
warm frames. The claim it checks (issue 17): the many-material frame costs at most twice the
one-material frame, plus the compile of its distinct keys.
"""
from __future__ import annotations

import math
import time

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade

from ..material import apply_sparkle
from ..core.params import SparkleParams
from ..core import footprint
from ..render.renderer import Renderer
from ..scene.types import look_at
from ..scene import StageScene
from .timing import TimingVariant, time_variants

DISTINCT_SCALES = 100  # the case: 250 materials with 100 distinct scales


def material_params(index: int) -> SparkleParams:
    """The sparkle params of material `index`: scale cycles through 100 values (so tau and
    the expected-value table differ), seed, colour and intensity differ per material; every
    switch of the variant key (counts, jitter, colour variation, fade, space, quality) is
    the default's."""
    hue = 2.0 * math.pi * index / 37.0
    colour = tuple(0.6 + 0.4 * math.cos(hue + k * 2.0 * math.pi / 3.0) for k in range(3))
    return SparkleParams(scale=50.0 + 0.5 * (index % DISTINCT_SCALES), seed=index,
                         color=colour, intensity=0.8 + 0.4 * ((index * 7) % 11) / 10.0)


def _quad(stage: Usd.Stage, path: str, x: float, z: float, size: float) -> Usd.Prim:
    mesh = UsdGeom.Mesh.Define(stage, path)
    h = 0.5 * size
    mesh.CreatePointsAttr([Gf.Vec3f(x - h, 0, z - h), Gf.Vec3f(x - h, 0, z + h),
                           Gf.Vec3f(x + h, 0, z + h), Gf.Vec3f(x + h, 0, z - h)])
    mesh.CreateExtentAttr([Gf.Vec3f(x - h, 0, z - h), Gf.Vec3f(x + h, 0, z + h)])
    mesh.CreateFaceVertexCountsAttr([4])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    mesh.CreateNormalsAttr([Gf.Vec3f(0, 1, 0)] * 4)
    mesh.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
    return mesh.GetPrim()


def _material(stage: Usd.Stage, path: str, params: SparkleParams) -> UsdShade.Material:
    material = UsdShade.Material.Define(stage, path)
    shader = UsdShade.Shader.Define(stage, f"{path}/PreviewSurface")
    shader.CreateIdAttr("UsdPreviewSurface")
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0.1, 0.1, 0.12))
    shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(0.4)
    material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    apply_sparkle(material, params)
    return material


def material_grid_stage(count: int, distinct: bool = True, shared: int = 0) -> Usd.Stage:
    """An in-memory stage of `count` 0.9 m quads on a 1 m grid in the XZ plane (Y up, metres),
    a sphere light above them and a camera looking down on them at 50 degrees. `distinct`: quad k
    is bound to /World/Looks/M_k with `material_params(k)`; otherwise every quad is bound to
    one material /World/Looks/M_<shared> with `material_params(shared)`."""
    if count < 1:
        raise ValueError(f"count must be >= 1, got {count}")
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())
    columns = math.ceil(math.sqrt(count))
    rows = math.ceil(count / columns)
    one = None if distinct else _material(stage, f"/World/Looks/M_{shared}",
                                          material_params(shared))
    for k in range(count):
        x = (k % columns) - 0.5 * (columns - 1)
        z = (k // columns) - 0.5 * (rows - 1)
        prim = _quad(stage, f"/World/Tiles/T_{k}", x, z, 0.9)
        material = one or _material(stage, f"/World/Looks/M_{k}", material_params(k))
        UsdShade.MaterialBindingAPI.Apply(prim).Bind(material)
    light = UsdLux.SphereLight.Define(stage, "/World/Light")
    light.CreateRadiusAttr(0.2)
    light.CreateIntensityAttr(30.0 * columns * columns)
    UsdGeom.Xformable(light).AddTranslateOp().Set(Gf.Vec3d(0.3 * columns, 0.8 * columns,
                                                           0.6 * columns))
    camera = UsdGeom.Camera.Define(stage, "/World/main_cam")  # the default camera name
    camera.CreateFocalLengthAttr(18.0)
    eye = (0.0, 0.8 * max(columns, rows), 0.9 * max(columns, rows) + 0.5)
    UsdGeom.Xformable(camera).AddTransformOp().Set(
        Gf.Matrix4d(*look_at(eye, (0.0, 0.0, 0.0)).T.ravel()))
    return stage


def _clear_table_caches() -> None:
    """Forget every per-material expected-value table, so a cold frame computes them."""
    footprint.clear_table_caches()


def materials_study(count: int = 250, resolution: tuple[int, int] = (480, 270),
                    repeat: int = 5, settle: int = 1, cold_repeat: int = 5) -> dict:
    """Time the `count`-material stage against the 1-material stage (module doc), interleaved.
    Cold frames: a fresh renderer with the table caches emptied, `cold_repeat` times each;
    their compile ms (preprocess + compile + link of the programs) is reported apart. Warm
    frames: `repeat` frames of one renderer per stage, each after `settle` untimed ones.
    Returns a JSON-ready dict with per-stage medians and the ratios many / one."""
    w, h = resolution
    scenes, load_ms = {}, {}
    for name, distinct in (("many", True), ("one", False)):
        start = time.perf_counter()
        scenes[name] = StageScene(material_grid_stage(count, distinct)).frame(0.0)
        load_ms[name] = (time.perf_counter() - start) * 1000.0
    # One-off costs of the process, not of a material: the GL context, the sorted quadrature
    # rows of the tables, the program (Mesa may cache its JIT code): paid here, untimed.
    warm = Renderer(w, h)
    try:
        warm.render(scenes["one"])
    finally:
        warm.release()
    stages = {name: {"materials": len(scenes[name].materials), "load_ms": load_ms[name],
                     "cold_frame_ms": [], "compile_ms": [], "warm_ms": []}
              for name in ("one", "many")}
    for _ in range(max(1, cold_repeat)):
        for name in ("one", "many"):  # cold frames: compile + tables + uploads + draw
            _clear_table_caches()
            renderer = Renderer(w, h)
            try:
                ms = renderer.time_frame(scenes[name])
                stats = renderer.stats
                stages[name]["cold_frame_ms"].append(ms)
                stages[name]["compile_ms"].append(stats.compile_ms)
                stages[name].update(draw_calls=stats.draw_calls,
                                    sparkle_materials=stats.sparkle_materials,
                                    programs=len(renderer.programs))
            finally:
                renderer.release()
    # warm frames: the bench's timing loop (interleaved, each after its settling renders)
    warm_variants = [TimingVariant(name, Renderer(w, h), prepare=lambda _, s=scenes[name]: s)
                     for name in ("one", "many")]
    try:
        time_variants([None], warm_variants, warmup=1, repeat=repeat, settle=settle)
        for v in warm_variants:
            stages[v.name]["warm_ms"] = list(v.times_ms)
    finally:
        for v in warm_variants:
            v.renderer.release()
    for entry in stages.values():
        less = [c - k for c, k in zip(entry["cold_frame_ms"], entry["compile_ms"])]
        entry["cold_median_ms"] = float(np.median(entry["cold_frame_ms"]))
        entry["compile_median_ms"] = float(np.median(entry["compile_ms"]))
        entry["cold_less_compile_median_ms"] = float(np.median(less))
        entry["warm_median_ms"] = float(np.median(entry["warm_ms"]))
    many, one = stages["many"], stages["one"]
    return {
        "count": count, "resolution": [w, h], "distinct_scales": min(count, DISTINCT_SCALES),
        "stages": stages,
        "ratio_cold_less_compile": many["cold_less_compile_median_ms"]
        / one["cold_less_compile_median_ms"],
        "ratio_warm": many["warm_median_ms"] / one["warm_median_ms"],
        # The claim: many <= 2 x one + the compile of many's distinct keys.
        "within_claim": bool(many["cold_median_ms"]
                             <= 2.0 * one["cold_less_compile_median_ms"]
                             + many["compile_median_ms"]),
    }
