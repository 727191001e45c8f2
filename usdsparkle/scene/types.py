"""Plain numpy scene arrays: what the USD loader produces and the renderers consume.

Conventions, fixed for every producer and consumer:
- Lengths are in **metres** (the loader multiplies by the stage's metersPerUnit).
- Matrices are (4, 4) float64 in **column-vector** convention, `p_world = M @ [p, 1]`
  (the transpose of a `Gf.Matrix4d`, which USD applies to row vectors).
- Positions stay in float64 in the prim's local space; the renderer draws camera-relative so a
  scene far from the origin keeps its precision.
- Colours are linear RGB.
- Nothing here refers to pxr: a renderer or a test can build a Scene from numpy alone.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import numpy as np

from ..core.params import SparkleParams


@dataclass
class MeshItem:
    """Triangles of one prim that share one material, in that prim's local space."""

    prim_path: str
    positions: np.ndarray  # (V, 3) float64, local space, metres
    normals: np.ndarray  # (V, 3) float32, local space, unit length
    tangents: np.ndarray  # (V, 3) float32, local space, unit, orthogonal to the normal
    indices: np.ndarray  # (T, 3) uint32, counter-clockwise front faces
    local_to_world: np.ndarray  # (4, 4) float64
    material_path: str | None = None  # key into Scene.materials; None: displayColor only
    uvs: np.ndarray | None = None  # (V, 2) float32, primvars:st
    colors: np.ndarray | None = None  # (V, 3) float32, displayColor
    double_sided: bool = False
    # PointInstancer: (K, 4, 4) float64 instance-to-local transforms; None for a plain prim.
    instance_transforms: np.ndarray | None = None
    uv_set: str | None = None  # name of the primvar `uvs` came from (st unless a material reads another)
    # Primvars the material reads through UsdPrimvarReader nodes: (V, C) float32 per vertex,
    # C = 1..4 as authored, by primvar name (MaterialData.primvar_inputs names them).
    primvars: dict[str, np.ndarray] = field(default_factory=dict)
    # True when positions or normals may differ from one frame to the next (UsdSkel
    # skinning, time-sampled points, topology or implicit-shape sizes): a renderer that
    # caches GPU geometry must re-upload such a mesh every frame; a False mesh has the same
    # positions and normals at every time.
    deforming: bool = False
    # (V, 3) float64 undeformed local positions of a skinned mesh's vertices (None for every
    # other mesh): the sparkle's object-space grid reads them, so flakes stay on the skin.
    rest_positions: np.ndarray | None = None
    # (V, 4) float32 unit quaternions (x, y, z, w) turning directions at each deformed vertex
    # back into the rest pose (the sparkle's object-space normal and view); None when unskinned.
    rest_rotations: np.ndarray | None = None

    @property
    def triangle_count(self) -> int:
        n = len(self.indices)
        return n * (1 if self.instance_transforms is None else len(self.instance_transforms))

    def world_from_instances(self) -> np.ndarray:
        """(K, 4, 4) float64: local_to_world after each instance's transform (K = 1, the
        identity, for a plain prim)."""
        inst = (np.eye(4)[None] if self.instance_transforms is None
                else np.asarray(self.instance_transforms, dtype=np.float64).reshape(-1, 4, 4))
        return np.asarray(self.local_to_world, dtype=np.float64)[None] @ inst


@dataclass
class TextureRef:
    """A UsdUVTexture feeding one UsdPreviewSurface input."""

    file: str  # resolved path on disk
    output: str = "rgb"  # which output of the texture is connected: rgb, r, g, b, a
    color_space: str = "auto"  # auto, sRGB or raw (sourceColorSpace)
    wrap_s: str = "useMetadata"  # black, clamp, repeat, mirror, useMetadata
    wrap_t: str = "useMetadata"
    scale: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    bias: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    fallback: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    # UsdTransform2d on the st input: applied as scale, then rotation (degrees), then translation.
    st_scale: tuple[float, float] = (1.0, 1.0)
    st_rotation: float = 0.0
    st_translation: tuple[float, float] = (0.0, 0.0)
    # Primvar the texture's UsdPrimvarReader_float2 reads; None: no reader, the mesh's default
    # UV set (MeshItem.uvs) is used.
    uv_set: str | None = None


@dataclass
class MtlxNetwork:
    """A MaterialX network ready for MaterialXGenGlsl (usdsparkle/mtlx/from_usd.py)."""

    document: str                       # canonical MaterialX XML (nodes n0, n1, ...; no files)
    surface_nodedef: str                # e.g. ND_standard_surface_surfaceshader
    textures: dict[str, "TextureRef"] = field(default_factory=dict)  # sampler -> image file

    @property
    def digest(self) -> str:
        """Hash of the network: equal for identical networks (the program cache key)."""
        return hashlib.sha1(self.document.encode()).hexdigest()


@dataclass
class MaterialData:
    """A UsdPreviewSurface (or its displayColor fallback) with optional sparkle params."""

    path: str
    # UsdPreviewSurface input values by their USD names (diffuseColor, roughness, metallic,
    # useSpecularWorkflow, specularColor, clearcoat, clearcoatRoughness, emissiveColor,
    # opacity, opacityThreshold, ior, occlusion); unauthored inputs carry the spec fallbacks.
    inputs: dict[str, float | tuple[float, ...]] = field(default_factory=dict)
    # Inputs fed by a UsdUVTexture, by the same names (plus "normal").
    textures: dict[str, TextureRef] = field(default_factory=dict)
    sparkle: SparkleParams | None = None
    # Inputs fed by a UsdPrimvarReader, input name -> primvar name (e.g. diffuseColor ->
    # "displayColor"): the mesh's MeshItem.primvars[name] where it has that primvar, else
    # `inputs`, which then holds the reader's fallback (the spec's zeros when unauthored).
    primvar_inputs: dict[str, str] = field(default_factory=dict)
    # Which shading the material's inputs come from: "UsdPreviewSurface", "displayColor" or
    # "MaterialX <nodedef>"; with MaterialX, `mtlx_shader` is its surface shader prim and
    # `inputs`/`textures` hold its UsdPreviewSurface mapping (scene/mtlx_materials.py).
    shading: str = "UsdPreviewSurface"
    mtlx_shader: str | None = None
    mtlx: MtlxNetwork | None = None  # the network the renderer generates GLSL from


@dataclass
class LightData:
    """One UsdLux light, already in world space and metres.

    `radiance` is intensity x 2^exposure x color (x colour temperature), divided by the area
    when `normalize` is on. The irradiance a light gives a point is computed by the renderer
    from `kind` and the geometry below.
    """

    prim_path: str
    kind: str  # "point", "sphere", "distant", "rect", "disk", "dome"
    radiance: tuple[float, float, float]
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)  # world, metres
    direction: tuple[float, float, float] = (0.0, 0.0, -1.0)  # world unit vector the light emits along
    radius: float = 0.0  # sphere / disk radius, metres
    width: float = 0.0  # rect, metres
    height: float = 0.0
    angle: float = 0.0  # distant: angular diameter, degrees
    # World axes of rect lights (unit): the rect spans width along u, height along v.
    axis_u: tuple[float, float, float] = (1.0, 0.0, 0.0)
    axis_v: tuple[float, float, float] = (0.0, 1.0, 0.0)
    # Distance beyond which the light's contribution is below visibility (renderer culls).
    range: float = float("inf")
    texture_file: str | None = None  # dome: latlong environment map (optional)


@dataclass
class CameraData:
    """A UsdGeomCamera at one time, in metres."""

    prim_path: str | None  # None for the framing camera made when the stage has none
    camera_to_world: np.ndarray  # (4, 4) float64; the camera looks down its local -Z, +Y up
    projection: str = "perspective"  # or "orthographic"
    focal_length: float = 0.05  # metres
    horizontal_aperture: float = 0.036  # metres
    vertical_aperture: float = 0.024
    horizontal_aperture_offset: float = 0.0
    vertical_aperture_offset: float = 0.0
    near: float = 0.1  # metres
    far: float = 1.0e6
    pixel_aspect: float = 1.0  # width / height of one image pixel (RenderSettings)

    @property
    def position(self) -> np.ndarray:
        return self.camera_to_world[:3, 3].copy()


def look_at(eye, target, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    """camera_to_world of a camera at `eye` looking at `target` (camera looks down -Z)."""
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    back = eye - target
    back /= np.linalg.norm(back)
    right = np.cross(up, back)
    if np.linalg.norm(right) < 1e-12:
        right = np.cross((0.0, 0.0, 1.0), back)
    right /= np.linalg.norm(right)
    true_up = np.cross(back, right)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = right, true_up, back, eye
    return m


@dataclass
class Scene:
    """Everything a renderer needs for one frame."""

    source: str  # file path (or "<memory>")
    time: float  # time code
    meters_per_unit: float
    up_axis: str  # "Y" or "Z"
    camera: CameraData
    meshes: list[MeshItem] = field(default_factory=list)
    materials: dict[str, MaterialData] = field(default_factory=dict)
    lights: list[LightData] = field(default_factory=list)
    bounds_min: tuple[float, float, float] = (0.0, 0.0, 0.0)  # world, metres
    bounds_max: tuple[float, float, float] = (0.0, 0.0, 0.0)
    warnings: list[str] = field(default_factory=list)

    @property
    def triangle_count(self) -> int:
        return sum(m.triangle_count for m in self.meshes)
