"""Readers that turn one gprim prim (UsdGeomMesh or an implicit shape) into SurfaceArrays.

A reader is made once per prim (per prototype prim for native instances) and keeps two caches:
the triangulation while the topology is not time-varying, and the finished surfaces while
nothing it reads is time-varying.
"""
from __future__ import annotations

import numpy as np
from pxr import Sdf, Usd, UsdGeom

from . import gprims
from .skinning import SkinnedMesh
from .surface import PolygonMesh, Primvar, SurfaceArrays, build_surfaces
from .topology import TopologyError, triangulate

# Primvars tried, in order, when no material names the UV set (after "st").
UV_FALLBACK_NAMES = ("st", "st0", "st_0", "UVMap", "uv", "map1")
MATERIAL_BIND_FAMILY = "materialBind"  # GeomSubset family that carries bindings
_UV_TYPES = {Sdf.ValueTypeNames.TexCoord2fArray.type, Sdf.ValueTypeNames.Float2Array.type}


def _varying(attr: Usd.Attribute | None) -> bool:
    return bool(attr) and attr.ValueMightBeTimeVarying()


def read_primvar(api: UsdGeom.PrimvarsAPI, name: str, tc: Usd.TimeCode) -> Primvar | None:
    """The primvar `name` at `tc` as numpy (None when absent or without a value)."""
    pv = api.GetPrimvar(name)
    if not pv or not pv.HasValue():
        return None
    value = pv.Get(tc)
    if value is None:
        return None
    values = np.asarray(value, dtype=np.float64)
    if values.ndim == 1:  # a constant Vec3 (not an array) or a flat array
        values = values.reshape(1, -1) if not pv.GetTypeName().isArray else values[:, None]
    indices = np.asarray(pv.GetIndices(tc), dtype=np.int64) if pv.IsIndexed() else None
    return Primvar(name=name, values=values, interpolation=str(pv.GetInterpolation()),
                   indices=indices)


def read_shading_primvar(api: UsdGeom.PrimvarsAPI, name: str, tc: Usd.TimeCode,
                         where: str, warnings: list[str]) -> Primvar | None:
    """A primvar that a material's UsdPrimvarReader reads: numeric, else None and a
    warning (a string or token primvar cannot feed a UsdPreviewSurface input)."""
    try:
        return read_primvar(api, name, tc)
    except (TypeError, ValueError):
        warnings.append(f"{where}: primvar {name!r} is not numeric; its primvar reader's "
                        f"fallback is used")
        return None


def skinned_normals(normals: Primvar | None, matrices: np.ndarray, face_vertex_indices,
                    normal_offsets: np.ndarray | None = None) -> Primvar | None:
    """Authored normals with the blend shapes' per-point `normal_offsets` added (then
    normalised, as UsdSkel does), carried by the per-point skinning matrices (row vectors);
    the surface builder renormalises. Per-face or constant normals cannot follow a per-point
    deformation, so they are dropped (the builder then computes normals from the skinned
    points). UsdSkel.BakeSkinning deforms only vertex and varying normals; faceVarying ones
    take the offsets of their face-vertex's point here."""
    if normals is None or normals.interpolation not in ("vertex", "varying", "faceVarying"):
        return None
    values = np.asarray(normals.values, dtype=np.float64).reshape(-1, 3)
    if normals.indices is not None:
        values = values[np.clip(normals.indices, 0, len(values) - 1)]
    if normals.interpolation == "faceVarying":
        point_of = face_vertex_indices
    else:
        point_of = np.arange(len(values))
    if len(point_of) != len(values) or (len(point_of) and point_of.max() >= len(matrices)):
        return None  # a size mismatch: let the builder compute normals
    if normal_offsets is not None and len(normal_offsets) == len(matrices):
        values = values + normal_offsets[point_of]
        length = np.linalg.norm(values, axis=1, keepdims=True)
        # A normal offset to nothing keeps a zero normal; the builder then gives a finite one.
        values = np.divide(values, length, out=np.zeros_like(values), where=length > 0)
    out = np.einsum("ni,nij->nj", values, matrices[point_of])
    return Primvar(normals.name, out, normals.interpolation)


def _primvar_varying(api: UsdGeom.PrimvarsAPI, name: str) -> bool:
    pv = api.GetPrimvar(name)
    return bool(pv) and (_varying(pv.GetAttr()) or (pv.IsIndexed() and _varying(pv.GetIndicesAttr())))


def uv_primvar_names(prim: Usd.Prim) -> list[str]:
    """Names of the prim's 2-component float primvars, the candidates for texture coordinates."""
    return [pv.GetPrimvarName() for pv in UsdGeom.PrimvarsAPI(prim).GetPrimvarsWithValues()
            if pv.GetTypeName().type in _UV_TYPES]


def choose_uv_names(available: list[str], requested: tuple[str, ...]) -> tuple[str, ...]:
    """UV sets to read: the ones materials request, plus a default set (st or a common
    alternative) so a texture without an explicit reader still has coordinates."""
    names = [n for n in requested if n in available]
    default = next((n for n in UV_FALLBACK_NAMES if n in available), None)
    if default is None and available:
        default = available[0]
    if default is not None and default not in names:
        names.append(default)
    return tuple(names)


def array_shape_problem(prim_path: str, arrays) -> str | None:
    """Why one of the mesh's `(name, value, width)` arrays cannot be read (None when all can):
    a value authored as a single element (`point3f points = (0, 0, 0)`, as in usd-wg's
    points_types and normals_types tests) or with the wrong number of components. width 3 is
    an array of 3-vectors, 0 an array of integers."""
    for name, value, width in arrays:
        if value is None:
            continue
        array = np.asarray(value)
        expected = "an array of 3-vectors" if width == 3 else "an integer array"
        if width == 3 and not (array.ndim == 2 and array.shape[1] == 3):
            kind = "a single value" if array.ndim < 2 else f"{array.shape[1]}-component"
            return f"{prim_path}: {name} is {kind}, not {expected} ({array.size} numbers)"
        if width == 0 and array.ndim != 1:
            return (f"{prim_path}: {name} is a single value, not {expected}" if array.ndim == 0
                    else f"{prim_path}: {name} is not {expected}")
    return None


class MeshReader:
    """UsdGeomMesh -> SurfaceArrays, one per face group (group 0: faces in no
    `materialBind` GeomSubset; group i: the faces of `subsets[i - 1]`)."""

    def __init__(self, prim: Usd.Prim, meters_per_unit: float, skin: SkinnedMesh | None = None):
        self.prim = prim
        self.path = str(prim.GetPath())
        self.skin = skin  # UsdSkel skinning target: points are deformed per frame
        self.mesh = UsdGeom.Mesh(prim)
        self.mpu = meters_per_unit
        self.api = UsdGeom.PrimvarsAPI(prim)
        self.subsets = UsdGeom.Subset.GetGeomSubsets(self.mesh, UsdGeom.Tokens.face,
                                                     MATERIAL_BIND_FAMILY)
        self.double_sided = bool(self.mesh.GetDoubleSidedAttr().Get())
        self.left_handed = self.mesh.GetOrientationAttr().Get() == UsdGeom.Tokens.leftHanded
        self.flat = self.mesh.GetSubdivisionSchemeAttr().Get() == UsdGeom.Tokens.none
        self.uv_available = uv_primvar_names(prim)
        m = self.mesh
        self._topology_varying = any(_varying(a) for a in (
            m.GetFaceVertexCountsAttr(), m.GetFaceVertexIndicesAttr(), m.GetHoleIndicesAttr()))
        self._varying_base = self._topology_varying or any(_varying(a) for a in (
            m.GetPointsAttr(), m.GetNormalsAttr())) or any(
            _primvar_varying(self.api, n) for n in ("normals", "displayColor")) or any(
            _varying(s.GetIndicesAttr()) for s in self.subsets) or bool(
            skin is not None and skin.time_varying)
        # Whether positions or normals may change from frame to frame (MeshItem.deforming).
        self.deforming = self._topology_varying or bool(skin is not None and skin.time_varying) \
            or any(_varying(a) for a in (m.GetPointsAttr(), m.GetNormalsAttr())) \
            or _primvar_varying(self.api, "normals")
        self._triangulation = None
        self._cache: dict[tuple, tuple[list[SurfaceArrays], list[str]]] = {}

    def surfaces(self, tc: Usd.TimeCode, requested_uvs: tuple[str, ...] = (),
                 requested_primvars: tuple[str, ...] = ()
                 ) -> tuple[list[SurfaceArrays], list[str]]:
        """The face groups at `tc` with the UV sets and the primvars (those materials read
        through UsdPrimvarReader nodes) requested; a primvar the prim lacks is left out."""
        uv_names = choose_uv_names(self.uv_available, requested_uvs)
        key = (uv_names, tuple(requested_primvars))
        static = not self._varying_base and not any(_primvar_varying(self.api, n)
                                                    for n in uv_names + key[1])
        if static and key in self._cache:
            return self._cache[key]
        result = self._build(tc, uv_names, key[1])
        if static:
            self._cache[key] = result
        return result

    def _build(self, tc, uv_names, primvar_names=()):
        m = self.mesh
        points = m.GetPointsAttr().Get(tc)
        counts = m.GetFaceVertexCountsAttr().Get(tc)
        indices = m.GetFaceVertexIndicesAttr().Get(tc)
        shape_problem = array_shape_problem(self.path, (("points", points, 3),
                                                        ("faceVertexCounts", counts, 0),
                                                        ("faceVertexIndices", indices, 0)))
        if shape_problem:
            return [], [shape_problem + "; mesh skipped"]
        if points is None or counts is None or indices is None or not len(points) \
                or not len(counts) or not len(indices):
            return [], []
        points = np.asarray(points, dtype=np.float64)
        holes = np.asarray(m.GetHoleIndicesAttr().Get(tc) or [], dtype=np.int64)
        normals = read_primvar(self.api, "normals", tc)
        normals_warning = None
        if normals is None and m.GetNormalsAttr().HasValue():
            value = m.GetNormalsAttr().Get(tc)
            bad_normals = array_shape_problem(self.path, (("normals", value, 3),))
            if bad_normals:
                normals_warning = bad_normals + "; ignored, normals computed from the faces"
            elif len(value):
                normals = Primvar("normals", np.asarray(value, dtype=np.float64),
                                  str(m.GetNormalsInterpolation()))
        warnings: list[str] = [normals_warning] if normals_warning else []
        rest_points = rest_rotations = None
        if self.skin is not None:
            rest_points = points * self.mpu
            deformed = self.skin.deform(points, tc)
            warnings.extend(deformed.warnings)
            points = deformed.points
            rest_rotations = deformed.rest_rotations
            normals = skinned_normals(normals, deformed.normal_matrices,
                                      np.asarray(indices, dtype=np.int64),
                                      deformed.normal_offsets)
        points = points * self.mpu
        face_count = len(counts)
        face_groups = None
        if self.subsets:
            face_groups = np.zeros(face_count, dtype=np.int64)
            for group, subset in enumerate(self.subsets, start=1):
                faces = np.asarray(subset.GetIndicesAttr().Get(tc) or [], dtype=np.int64)
                outside = (faces < 0) | (faces >= face_count)
                if outside.any():
                    warnings.append(f"{subset.GetPath()}: {np.count_nonzero(outside)} face "
                                    f"indices outside the mesh's {face_count} faces ignored")
                face_groups[faces[~outside]] = group
        mesh = PolygonMesh(
            name=self.path, points=points, counts=np.asarray(counts), indices=np.asarray(indices),
            holes=holes, left_handed=self.left_handed, normals=normals,
            uv_sets={n: pv for n in uv_names if (pv := read_primvar(self.api, n, tc)) is not None},
            color=read_primvar(self.api, "displayColor", tc), face_groups=face_groups,
            primvars={n: pv for n in primvar_names
                      if (pv := read_shading_primvar(self.api, n, tc, self.path, warnings))
                      is not None},
            flat_normals=self.flat, rest_points=rest_points, rest_rotations=rest_rotations)
        try:
            if not self._topology_varying and self._triangulation is not None:
                tri = self._triangulation
            else:
                tri = triangulate(mesh.counts, mesh.indices, len(points), holes, self.left_handed)
                if not self._topology_varying:
                    self._triangulation = tri
            surfaces, more = build_surfaces(mesh, tri, tangent_uv=uv_names[0] if uv_names else None)
        except TopologyError as exc:
            return [], [f"{self.path}: {exc}; mesh skipped"]
        return surfaces, warnings + more



class GprimReader:
    """An implicit UsdGeom shape (Sphere, Cube, Cylinder, Cone, Capsule, Plane) -> one
    SurfaceArrays tessellated in metres."""

    KINDS = ("Sphere", "Cube", "Cylinder", "Cylinder_1", "Cone", "Capsule", "Capsule_1", "Plane")

    def __init__(self, prim: Usd.Prim, meters_per_unit: float):
        self.prim = prim
        self.path = str(prim.GetPath())
        self.kind = prim.GetTypeName()
        self.mpu = meters_per_unit
        self.subsets = []
        self.uv_available = ["st"]
        self.double_sided = bool(UsdGeom.Gprim(prim).GetDoubleSidedAttr().Get())
        self._attrs = [a for a in prim.GetAttributes()
                       if a.GetName() in ("radius", "radiusTop", "radiusBottom", "height",
                                          "size", "width", "length", "axis",
                                          "primvars:displayColor")]
        self._static = not any(_varying(a) for a in self._attrs)
        self.deforming = any(_varying(a) for a in self._attrs
                             if a.GetName() != "primvars:displayColor")
        self._cached = None

    def _get(self, name, tc):
        return self.prim.GetAttribute(name).Get(tc)

    def surfaces(self, tc: Usd.TimeCode, requested_uvs: tuple[str, ...] = (),
                 requested_primvars: tuple[str, ...] = ()
                 ) -> tuple[list[SurfaceArrays], list[str]]:
        """The tessellated shape at `tc`; requested primvars must be constant here (an
        implicit shape has no authored points to vary over)."""
        key = tuple(requested_primvars)
        static = self._static and not any(_primvar_varying(UsdGeom.PrimvarsAPI(self.prim), n)
                                          for n in key)
        if static and self._cached is not None and self._cached[0] == key:
            return self._cached[1]
        result = self._build(tc)
        surfaces, warnings = result
        for name in key:
            pv = read_shading_primvar(UsdGeom.PrimvarsAPI(self.prim), name, tc, self.path,
                                      warnings)
            if pv is None or not len(pv.values):
                continue
            value = self._first_value(pv, f"primvar {name!r}", warnings)
            for surface in surfaces:
                surface.primvars[name] = np.broadcast_to(
                    np.asarray(value, np.float32).ravel(),
                    (len(surface.positions), np.asarray(value).size)).copy()
        if static:
            self._cached = (key, result)
        return result

    def _first_value(self, pv: Primvar, what: str, warnings: list[str]) -> np.ndarray:
        """The one value a shape with no authored points takes from a primvar: its first."""
        if pv.interpolation != "constant" and len(pv.values) > 1:
            warnings.append(f"{self.path}: {what} with {pv.interpolation} interpolation on a "
                            f"{self.kind}: its first value used")
        return pv.values[0 if pv.indices is None or not len(pv.indices) else int(pv.indices[0])]

    def _build(self, tc):
        mpu, kind, warnings = self.mpu, self.kind, []
        get = lambda name: float(self._get(name, tc)) * mpu  # noqa: E731
        axis = str(self._get("axis", tc) or "Z")
        if kind == "Sphere":
            shape = gprims.sphere(get("radius"))
        elif kind == "Cube":
            shape = gprims.cube(get("size"))
        elif kind == "Cylinder":
            r = get("radius")
            shape = gprims.frustum(r, r, get("height"))
        elif kind == "Cylinder_1":
            shape = gprims.frustum(get("radiusBottom"), get("radiusTop"), get("height"))
        elif kind == "Cone":
            shape = gprims.frustum(get("radius"), 0.0, get("height"))
        elif kind == "Capsule":
            shape = gprims.capsule(get("radius"), get("height"))
        elif kind == "Capsule_1":
            top, bottom = get("radiusTop"), get("radiusBottom")
            if abs(top - bottom) > 1e-9 * max(top, bottom, 1e-30):
                warnings.append(f"{self.path}: Capsule_1 with different radii drawn with "
                                f"their mean radius")
            shape = gprims.capsule(0.5 * (top + bottom), get("height"))
        else:  # Plane
            shape = gprims.plane(get("width"), get("length"), axis)
            axis = "Z"  # the plane is already built facing its axis
        color = read_primvar(UsdGeom.PrimvarsAPI(self.prim), "displayColor", tc)
        rgb = None
        if color is not None and len(color.values):
            rgb = self._first_value(color, "displayColor", warnings)[:3]
        surface = gprims.to_surface(*shape, axis=axis, color=rgb)
        if not len(surface.indices):
            warnings.append(f"{self.path}: {kind} has zero size; skipped")
            return [], warnings
        return [surface], warnings
