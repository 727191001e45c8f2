"""Polygon mesh (numpy) -> per-material triangle surfaces with per-vertex attributes.

This is the pxr-free core of mesh loading. Each primvar is looked up per triangle corner
through its interpolation (and its indices), output vertices are the distinct combinations of
those lookups, so a vertex is split only where some attribute really differs (a UV seam, a
hard edge) and shared everywhere else.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .frames import (accumulate, degenerate_triangles, normalize_rows, triangle_cross,
                     vertex_tangents)
from .topology import Triangulation, triangulate


@dataclass
class Primvar:
    """A primvar's values (K, C), interpolation and optional indices (indexed primvar)."""

    name: str
    values: np.ndarray
    interpolation: str = "vertex"
    indices: np.ndarray | None = None


@dataclass
class PolygonMesh:
    """A UsdGeomMesh read into numpy at one time; points already in metres."""

    name: str  # prim path, for warnings
    points: np.ndarray  # (P, 3) float64
    counts: np.ndarray  # faceVertexCounts
    indices: np.ndarray  # faceVertexIndices
    holes: np.ndarray | None = None
    left_handed: bool = False
    normals: Primvar | None = None
    uv_sets: dict[str, Primvar] = field(default_factory=dict)
    color: Primvar | None = None
    # Primvars that materials read through UsdPrimvarReader nodes, by name.
    primvars: dict[str, Primvar] = field(default_factory=dict)
    face_groups: np.ndarray | None = None  # (F,) int group of each face (GeomSubsets)
    flat_normals: bool = False  # computed normals per face (subdivisionScheme none)
    # (P, 3) undeformed points, metres, when `points` are deformed (UsdSkel): the sparkle's
    # object-space grid reads these so the flakes stay on the skin.
    rest_points: np.ndarray | None = None
    rest_rotations: np.ndarray | None = None  # (P, 4) quaternions: deformed -> rest directions


@dataclass
class SurfaceArrays:
    """Triangles of one face group with every attribute per vertex."""

    group: int
    positions: np.ndarray  # (V, 3) float64
    normals: np.ndarray  # (V, 3) float32 unit
    tangents: np.ndarray  # (V, 3) float32 unit, orthogonal to the normal
    indices: np.ndarray  # (T, 3) uint32
    uvs: dict[str, np.ndarray] = field(default_factory=dict)  # (V, 2) float32 by primvar name
    colors: np.ndarray | None = None  # (V, 3) float32
    # Primvars read by materials' UsdPrimvarReader nodes: (V, C) float32 by primvar name.
    primvars: dict[str, np.ndarray] = field(default_factory=dict)
    rest_positions: np.ndarray | None = None  # (V, 3) float64, undeformed (skinned meshes)
    rest_rotations: np.ndarray | None = None  # (V, 4) float32 quaternions, deformed -> rest


class PrimvarError(ValueError):
    """A primvar's size does not match its interpolation."""


def corner_lookup(pv: Primvar, tri: Triangulation, tri_points: np.ndarray,
                  point_count: int, corner_count: int, keep: np.ndarray) -> np.ndarray:
    """(T, 3) indices into `pv.values` for each kept triangle corner."""
    interp = pv.interpolation
    if interp in ("vertex", "varying"):
        idx, expected = tri_points, point_count
    elif interp == "faceVarying":
        idx, expected = tri.corners[keep], corner_count
    elif interp == "uniform":
        idx, expected = np.repeat(tri.faces[keep][:, None], 3, axis=1), tri.face_count
    elif interp == "constant":
        idx, expected = np.zeros_like(tri_points), 1
    else:
        raise PrimvarError(f"primvar {pv.name!r} has unknown interpolation {interp!r}")
    value_count = len(pv.values)
    if pv.indices is not None:
        table = np.asarray(pv.indices, dtype=np.int64)
        if len(table) < expected:
            raise PrimvarError(f"primvar {pv.name!r} ({interp}) has {len(table)} indices, "
                               f"needs {expected}")
        if len(table) and (table.min() < 0 or table.max() >= value_count):
            raise PrimvarError(f"primvar {pv.name!r} has indices outside its {value_count} "
                               f"values")
        return table[idx]
    if value_count < expected:
        raise PrimvarError(f"primvar {pv.name!r} ({interp}) has {value_count} values, "
                           f"needs {expected}")
    return idx


def _combine_keys(columns: list[np.ndarray]) -> np.ndarray:
    """One int64 key per row that differs exactly where some column differs."""
    key = columns[0].astype(np.int64)
    for col in columns[1:]:
        span = int(col.max()) + 1 if col.size else 1
        if (int(key.max()) + 1 if key.size else 1) * span >= 2 ** 62:
            key = np.unique(key, return_inverse=True)[1].ravel()
        key = key * span + col
    return key


def build_surfaces(mesh: PolygonMesh, tri: Triangulation | None = None,
                   tangent_uv: str | None = None) -> tuple[list[SurfaceArrays], list[str]]:
    """Triangulate `mesh` (or reuse the cached `tri`) and split it into one SurfaceArrays per
    face group. Returns the surfaces and warnings (each names the mesh). Raises TopologyError
    when the counts and indices are unusable."""
    warnings: list[str] = []
    name = mesh.name
    points = np.asarray(mesh.points, dtype=np.float64)
    point_count = len(points)
    if tri is None:
        tri = triangulate(mesh.counts, mesh.indices, point_count, mesh.holes, mesh.left_handed)
    if tri.dropped_small:
        warnings.append(f"{name}: {tri.dropped_small} faces with fewer than 3 vertices dropped")
    fvi = np.asarray(mesh.indices, dtype=np.int64).ravel()
    corner_count = fvi.size
    tri_points = fvi[tri.corners]

    keep = np.ones(len(tri_points), dtype=bool)
    finite_point = np.isfinite(points).all(axis=1)
    if not finite_point.all():
        finite_tri = finite_point[tri_points].all(axis=1)
        keep &= finite_tri
        warnings.append(f"{name}: {np.count_nonzero(~finite_point)} points are NaN or "
                        f"infinite; {np.count_nonzero(~finite_tri)} triangles using them dropped")
    degenerate = np.zeros_like(keep)
    if keep.any():
        degenerate[keep] = degenerate_triangles(points, tri_points[keep])
    if degenerate.any():
        keep &= ~degenerate
        warnings.append(f"{name}: {np.count_nonzero(degenerate)} degenerate (zero-area) "
                        f"triangles dropped")
    tri_points = tri_points[keep]
    faces = tri.faces[keep]
    if not len(tri_points):
        return [], warnings

    cross = triangle_cross(points, tri_points)
    face_normals, _ = normalize_rows(cross)  # non-degenerate, so all valid

    def lookup(pv: Primvar) -> np.ndarray | None:
        try:
            return corner_lookup(pv, tri, tri_points, point_count, corner_count, keep)
        except PrimvarError as exc:
            warnings.append(f"{name}: {exc}; ignored")
            return None

    # Normals: authored (any interpolation), else smooth area-weighted or flat per face.
    normal_values = normal_index = None
    if mesh.normals is not None:
        normal_index = lookup(mesh.normals)
        if normal_index is not None:
            normal_values = np.asarray(mesh.normals.values, dtype=np.float64).reshape(-1, 3)
    authored_normals = normal_index is not None
    if not authored_normals:
        if mesh.flat_normals:
            normal_values = accumulate(cross, faces, tri.face_count)
            normal_index = np.repeat(faces[:, None], 3, axis=1)
        else:
            # Each polygon's area-weighted normal goes to every one of its corners (not per
            # fan triangle, which would weigh a polygon's first corner more).
            face_cross = accumulate(cross, faces, tri.face_count)
            counts = np.asarray(mesh.counts, dtype=np.int64).ravel()
            corner_faces = np.repeat(np.arange(tri.face_count), counts)
            used = np.zeros(tri.face_count, dtype=bool)
            used[faces] = True
            kept_corners = used[corner_faces]
            normal_values = accumulate(face_cross[corner_faces[kept_corners]], fvi[kept_corners],
                                       point_count)
            normal_index = tri_points
    normal_values, normal_ok = normalize_rows(normal_values)
    bad_corner = ~normal_ok[normal_index]
    if bad_corner.any():
        # Repair: such corners take their triangle's face normal (appended after the values).
        if authored_normals:
            warnings.append(f"{name}: {np.count_nonzero(bad_corner)} corners with zero-length "
                            f"or NaN normals repaired with face normals")
        tri_ids = np.repeat(np.arange(len(tri_points))[:, None], 3, axis=1)
        normal_index = np.where(bad_corner, len(normal_values) + tri_ids, normal_index)
        normal_values = np.concatenate([normal_values, face_normals])

    uv_lookups: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for uv_name, pv in mesh.uv_sets.items():
        values = np.asarray(pv.values, dtype=np.float64)
        if values.ndim != 2 or values.shape[1] < 2:
            warnings.append(f"{name}: primvar {uv_name!r} is not 2-component; ignored")
            continue
        idx = lookup(pv)
        if idx is not None:
            uv_lookups[uv_name] = (values[:, :2], idx)
    color_lookup = None
    if mesh.color is not None:
        values = np.asarray(mesh.color.values, dtype=np.float64).reshape(-1, 3)
        idx = lookup(mesh.color)
        if idx is not None:
            color_lookup = (values, idx)

    shading_lookups: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for pv_name, pv in mesh.primvars.items():
        values = np.asarray(pv.values, dtype=np.float64)
        values = values.reshape(len(values), -1) if values.size else values.reshape(0, 1)
        if not 1 <= values.shape[1] <= 4:
            warnings.append(f"{name}: primvar {pv_name!r} has {values.shape[1]} components "
                            f"per element; a primvar reader reads 1 to 4; ignored")
            continue
        idx = lookup(pv)
        if idx is not None:
            shading_lookups[pv_name] = (values, idx)

    # Output vertices: distinct combinations of the per-corner lookups.
    columns = [tri_points.ravel()]
    for idx in [normal_index] + [i for _, i in uv_lookups.values()] + \
               ([color_lookup[1]] if color_lookup else []) + \
               [i for _, i in shading_lookups.values()]:
        if idx is tri_points or not idx.any():
            continue  # same as the point index, or constant: splits nothing
        columns.append(idx.ravel())
    key = _combine_keys(columns)
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    vertex_tris = inverse.reshape(-1, 3)

    positions = points[columns[0][first]]
    rest = None if mesh.rest_points is None else \
        np.asarray(mesh.rest_points, np.float64)[columns[0][first]]
    rest_q = None if mesh.rest_rotations is None else \
        np.asarray(mesh.rest_rotations, np.float32)[columns[0][first]]
    normals = normal_values[normal_index.ravel()[first]]
    uvs = {n: v[i.ravel()[first]] for n, (v, i) in uv_lookups.items()}
    colors = color_lookup[0][color_lookup[1].ravel()[first]] if color_lookup else None
    shading = {n: v[i.ravel()[first]] for n, (v, i) in shading_lookups.items()}

    if mesh.face_groups is not None:
        tri_groups = np.asarray(mesh.face_groups, dtype=np.int64)[faces]
        groups = np.unique(tri_groups)
    else:
        tri_groups, groups = None, np.zeros(1, dtype=np.int64)
    tangent_uv = tangent_uv if tangent_uv in uvs else next(iter(uvs), None)
    surfaces = []
    for group in groups:
        if tri_groups is None:
            tris, used = vertex_tris, None
        else:
            used, local = np.unique(vertex_tris[tri_groups == group], return_inverse=True)
            tris = local.reshape(-1, 3)
        pick = (lambda a: a) if used is None else (lambda a: a[used])
        n = pick(normals)
        group_uvs = {k: pick(v) for k, v in uvs.items()}
        tangents = vertex_tangents(pick(positions), n, tris,
                                   group_uvs.get(tangent_uv) if tangent_uv else None)
        surfaces.append(SurfaceArrays(
            group=int(group), positions=pick(positions), normals=_unit_f32(n),
            tangents=_unit_f32(tangents), indices=tris.astype(np.uint32),
            uvs={k: v.astype(np.float32) for k, v in group_uvs.items()},
            colors=None if colors is None else pick(colors).astype(np.float32),
            primvars={k: pick(v).astype(np.float32) for k, v in shading.items()},
            rest_positions=None if rest is None else pick(rest),
            rest_rotations=None if rest_q is None else pick(rest_q)))
    return surfaces, warnings


def _unit_f32(v: np.ndarray) -> np.ndarray:
    """float32 copy renormalised after the cast (so lengths are 1 in float32 too)."""
    out = v.astype(np.float32)
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    return out
