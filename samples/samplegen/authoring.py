"""Writing the samples' USD: stage metadata, meshes, materials, lights, cameras, atomic saves.

Every stage the samples write is in metres (metersPerUnit = 1), Y up, 24 time codes per
second, with start and end time codes authored and its camera named `main_cam` (the camera
usdrecord picks by default).
"""
from __future__ import annotations

import contextlib
import math
from pathlib import Path
from typing import Iterator, Sequence

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade, Vt

from usdsparkle import SparkleParams, apply_sparkle
from usdsparkle.atomic import atomic_path

from .geometry import MeshData

FPS = 24.0
CAMERA_NAME = "main_cam"
MATRIX_DECIMALS = 6


def usd_version() -> str:
    """The usd-core version writing the files, e.g. "0.26.11" (recorded in every layer: the
    byte-for-byte test only holds for the same USD version)."""
    return ".".join(str(n) for n in Usd.GetVersion())


def set_layer_units(stage: Usd.Stage) -> None:
    """Metres, Y up, and the generator's name and USD version in customLayerData."""
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    stage.GetRootLayer().customLayerData = {"generator": "samples/generate.py",
                                            "usdVersion": usd_version()}


def set_stage_metadata(stage: Usd.Stage, doc: str, start: float, end: float) -> None:
    """Units, axis, frame rate, frame range and a description on the root layer."""
    set_layer_units(stage)
    stage.SetTimeCodesPerSecond(FPS)
    stage.SetFramesPerSecond(FPS)
    stage.SetStartTimeCode(start)
    stage.SetEndTimeCode(end)
    stage.GetRootLayer().documentation = doc


def define_root(stage: Usd.Stage, name: str = "World") -> Usd.Prim:
    """The default prim every sample keeps its content under."""
    root = UsdGeom.Xform.Define(stage, f"/{name}").GetPrim()
    stage.SetDefaultPrim(root)
    return root


@contextlib.contextmanager
def new_layer_stage(target: Path) -> Iterator[Usd.Stage]:
    """A stage whose root layer is written to `target` when the block ends.

    The layer lives at a temporary name beside the target while it is authored, so relative
    references to files already written there resolve, and it replaces `target` atomically.
    """
    target.parent.mkdir(parents=True, exist_ok=True)  # the generator owns its --out tree
    with atomic_path(target) as tmp:
        layer = Sdf.Layer.CreateNew(str(tmp))
        if layer is None:
            raise OSError(f"could not create {tmp}")
        stage = Usd.Stage.Open(layer)
        yield stage
        if not layer.Save():
            raise OSError(f"could not write {target}")
        del stage


def save_in_memory_stage(stage: Usd.Stage, target: Path) -> None:
    """Write an in-memory stage's root layer to `target` (format from the extension)."""
    target.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(target) as tmp:
        if not stage.GetRootLayer().Export(str(tmp)):
            raise OSError(f"could not write {target}")


def define_mesh(stage: Usd.Stage, path: str, mesh: MeshData) -> UsdGeom.Mesh:
    """A polygonal (not subdivided) triangle mesh with vertex normals, st and extent."""
    usd_mesh = UsdGeom.Mesh.Define(stage, path)
    points = Vt.Vec3fArray.FromNumpy(mesh.points.astype(np.float32))
    usd_mesh.CreatePointsAttr(points)
    usd_mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(
        np.full(mesh.triangle_count, 3, dtype=np.int32)))
    usd_mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(
        mesh.triangles.reshape(-1).astype(np.int32)))
    usd_mesh.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(mesh.normals.astype(np.float32)))
    usd_mesh.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
    st = UsdGeom.PrimvarsAPI(usd_mesh).CreatePrimvar(
        "st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex)
    st.Set(Vt.Vec2fArray.FromNumpy(mesh.st.astype(np.float32)))
    usd_mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    usd_mesh.CreateExtentAttr(UsdGeom.Mesh.ComputeExtent(points))
    return usd_mesh


def set_transform(prim: Usd.Prim, translate: Sequence[float] = (0.0, 0.0, 0.0),
                  rotate_y: float = 0.0, scale: float = 1.0) -> None:
    """Translate, then rotate about Y (degrees), then uniform scale: the common xform stack."""
    xform = UsdGeom.Xformable(prim)
    xform.AddTranslateOp().Set(Gf.Vec3d(*(round(float(c), 6) for c in translate)))
    if rotate_y:
        xform.AddRotateYOp().Set(round(float(rotate_y), 4))
    if scale != 1.0:
        xform.AddScaleOp().Set(Gf.Vec3f(round(float(scale), 5)))


def define_preview_material(stage: Usd.Stage, path: str, *, diffuse: Sequence[float],
                            roughness: float = 0.5, metallic: float = 0.0,
                            clearcoat: float = 0.0, clearcoat_roughness: float = 0.01,
                            specular_color: Sequence[float] | None = None,
                            opacity: float = 1.0,
                            sparkle: SparkleParams | None = None) -> UsdShade.Material:
    """A Material with a UsdPreviewSurface feeding its surface output, and SparkleMaterialAPI
    with every input authored when `sparkle` is given."""
    material = UsdShade.Material.Define(stage, path)
    shader = UsdShade.Shader.Define(stage, f"{path}/PreviewSurface")
    shader.CreateIdAttr("UsdPreviewSurface")
    f3 = Sdf.ValueTypeNames.Color3f
    fl = Sdf.ValueTypeNames.Float
    shader.CreateInput("diffuseColor", f3).Set(Gf.Vec3f(*(round(float(c), 4) for c in diffuse)))
    shader.CreateInput("roughness", fl).Set(round(float(roughness), 4))
    shader.CreateInput("metallic", fl).Set(round(float(metallic), 4))
    if clearcoat:
        shader.CreateInput("clearcoat", fl).Set(round(float(clearcoat), 4))
        shader.CreateInput("clearcoatRoughness", fl).Set(round(float(clearcoat_roughness), 4))
    if specular_color is not None:
        shader.CreateInput("useSpecularWorkflow", Sdf.ValueTypeNames.Int).Set(1)
        shader.CreateInput("specularColor", f3).Set(Gf.Vec3f(*(float(c) for c in specular_color)))
    if opacity != 1.0:
        shader.CreateInput("opacity", fl).Set(round(float(opacity), 4))
    material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    if sparkle is not None:
        apply_sparkle(material, sparkle)
    return material


def bind(prim: Usd.Prim, material: UsdShade.Material) -> None:
    """Bind `material` to `prim` (applies MaterialBindingAPI)."""
    UsdShade.MaterialBindingAPI.Apply(prim).Bind(material)


def point_light_intensity(irradiance: float, distance: float, radius: float) -> float:
    """Intensity of a sphere light of `radius` that gives `irradiance` at `distance`
    (docs/model.md: E = Le pi r^2 / d^2), rounded to a whole number."""
    return float(round(irradiance * distance * distance / (math.pi * radius * radius)))


def define_point_light(stage: Usd.Stage, path: str, position: Sequence[float], intensity: float,
                       color: Sequence[float] = (1.0, 1.0, 1.0),
                       radius: float = 0.05) -> UsdLux.SphereLight:
    """A SphereLight with treatAsPoint: the paper's point light."""
    light = UsdLux.SphereLight.Define(stage, path)
    light.CreateTreatAsPointAttr(True)
    light.CreateRadiusAttr(float(radius))
    light.CreateIntensityAttr(float(intensity))
    light.CreateColorAttr(Gf.Vec3f(*(round(float(c), 4) for c in color)))
    UsdGeom.Xformable(light).AddTranslateOp().Set(Gf.Vec3d(*(round(float(c), 5) for c in position)))
    return light


def look_at(eye: Sequence[float], target: Sequence[float],
            up: Sequence[float] = (0.0, 1.0, 0.0)) -> Gf.Matrix4d:
    """Camera-to-world matrix (USD row-vector convention) of a camera at `eye` looking at
    `target`: the camera's -Z points at the target, +Y as close to `up` as possible."""
    eye_v = np.asarray(eye, dtype=np.float64)
    back = eye_v - np.asarray(target, dtype=np.float64)
    back = back / np.sqrt(np.sum(back * back))
    right = np.cross(np.asarray(up, dtype=np.float64), back)
    right = right / np.sqrt(np.sum(right * right))
    true_up = np.cross(back, right)
    rows = np.zeros((4, 4))
    rows[0, :3], rows[1, :3], rows[2, :3], rows[3, :3] = right, true_up, back, eye_v
    rows[3, 3] = 1.0
    rows = np.round(rows, MATRIX_DECIMALS) + 0.0
    return Gf.Matrix4d(*(float(x) for x in rows.reshape(-1)))


def define_camera(stage: Usd.Stage, parent: str, eye: Sequence[float], target: Sequence[float], *,
                  focal_length: float = 35.0, horizontal_aperture: float = 36.0,
                  vertical_aperture: float = 20.25, near: float = 0.05,
                  far: float = 1000.0) -> UsdGeom.Camera:
    """The `main_cam` camera under `parent`, looking from `eye` at `target` (16:9 aperture).

    Focal length and apertures are in tenths of a scene unit; only their ratio (the field of
    view) matters here, since fStop stays 0 (no depth of field).
    """
    camera = UsdGeom.Camera.Define(stage, f"{parent}/{CAMERA_NAME}")
    camera.CreateProjectionAttr(UsdGeom.Tokens.perspective)
    camera.CreateFocalLengthAttr(float(focal_length))
    camera.CreateHorizontalApertureAttr(float(horizontal_aperture))
    camera.CreateVerticalApertureAttr(float(vertical_aperture))
    camera.CreateClippingRangeAttr(Gf.Vec2f(near, far))
    UsdGeom.Xformable(camera).AddTransformOp().Set(look_at(eye, target))
    return camera


def animate_camera(camera: UsdGeom.Camera, frames: Sequence[float], eyes: np.ndarray,
                   targets: np.ndarray) -> None:
    """Replace the camera's transform with one time sample per frame."""
    op = UsdGeom.Xformable(camera).GetOrderedXformOps()[0]
    op.GetAttr().Clear()
    for frame, eye, target in zip(frames, eyes, targets):
        op.Set(look_at(eye, target), Usd.TimeCode(float(frame)))


def orbit_eye(target: Sequence[float], distance: float, elevation_deg: float,
              azimuth_deg: float) -> tuple[float, float, float]:
    """A point `distance` from `target`, `elevation_deg` above its horizon, at `azimuth_deg`
    around +Y measured from +Z towards +X."""
    el, az = math.radians(elevation_deg), math.radians(azimuth_deg)
    horizontal = distance * math.cos(el)
    x = target[0] + horizontal * math.sin(az)
    y = target[1] + distance * math.sin(el)
    z = target[2] + horizontal * math.cos(az)
    return (round(x, 6), round(y, 6), round(z, 6))
