"""Pure-numpy parts of scene loading: triangulation, attribute splitting, frames, shapes."""
from __future__ import annotations

import numpy as np
import pytest

from usdsparkle.scene import gprims
from usdsparkle.scene.frames import orthonormal_tangent, vertex_tangents
from usdsparkle.scene.surface import PolygonMesh, Primvar, build_surfaces
from usdsparkle.scene.topology import TopologyError, triangulate


def _unit(v):
    return np.allclose(np.linalg.norm(v, axis=1), 1.0, atol=1e-5)


def _grid(n):
    """n x n quads on z = 0, with per-corner (faceVarying) st = xy / n."""
    xs, ys = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="xy")
    points = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], 1).astype(float)
    i = np.arange(n)[None, :] + np.arange(n)[:, None] * (n + 1)
    quads = np.stack([i, i + 1, i + n + 2, i + n + 1], -1).reshape(-1)
    return points, np.full(n * n, 4), quads


def test_fan_triangulation_counts_and_holes():
    counts = np.array([3, 4, 5, 6])
    indices = np.arange(counts.sum()) % 6
    tri = triangulate(counts, indices, 6)
    assert len(tri.corners) == 1 + 2 + 3 + 4
    assert np.array_equal(np.bincount(tri.faces), [1, 2, 3, 4])
    holed = triangulate(counts, indices, 6, holes=np.array([1, 3]))
    assert len(holed.corners) == 1 + 3
    assert set(holed.faces) == {0, 2}


def test_fan_triangles_share_the_first_corner_and_stay_inside_the_face():
    tri = triangulate(np.array([5]), np.arange(5), 5)
    assert np.array_equal(tri.corners, [[0, 1, 2], [0, 2, 3], [0, 3, 4]])


def test_left_handed_flips_winding():
    points = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    right, _ = build_surfaces(PolygonMesh("/r", points, np.array([4]), np.arange(4)))
    left, _ = build_surfaces(PolygonMesh("/l", points, np.array([4]), np.arange(4),
                                         left_handed=True))
    assert right[0].normals[0] == pytest.approx([0, 0, 1])
    assert left[0].normals[0] == pytest.approx([0, 0, -1])
    p = left[0].positions
    a, b, c = (p[left[0].indices[0, k]] for k in range(3))
    assert np.cross(b - a, c - a)[2] < 0  # clockwise seen from +z, i.e. facing -z


def test_bad_topology_is_reported():
    with pytest.raises(TopologyError, match="sum to"):
        triangulate(np.array([4]), np.arange(3), 4)
    with pytest.raises(TopologyError, match="outside"):
        triangulate(np.array([3]), np.array([0, 1, 9]), 4)


def test_faceVarying_st_splits_vertices_only_at_seams():
    points, counts, quads = _grid(2)
    # Indexed faceVarying st equal to the point's xy: no seam, so no split.
    st = Primvar("st", points[:, :2] / 2, "faceVarying", indices=quads)
    (surface,), _ = build_surfaces(PolygonMesh("/g", points, counts, quads, uv_sets={"st": st}))
    assert len(surface.positions) == 9
    assert np.allclose(surface.uvs["st"], surface.positions[:, :2] / 2)
    # Unindexed faceVarying: every corner its own value, so 16 corners -> 16 vertices.
    st = Primvar("st", points[quads][:, :2] / 2, "faceVarying")
    (surface,), _ = build_surfaces(PolygonMesh("/g", points, counts, quads, uv_sets={"st": st}))
    assert len(surface.positions) == 16
    assert np.allclose(surface.uvs["st"], surface.positions[:, :2] / 2)


@pytest.mark.parametrize("interpolation", ["constant", "uniform", "vertex", "varying",
                                           "faceVarying"])
def test_normals_at_every_interpolation(interpolation):
    points, counts, quads = _grid(2)
    size = {"constant": 1, "uniform": 4, "vertex": 9, "varying": 9, "faceVarying": 16}
    values = np.tile([0.0, 0.0, 2.0], (size[interpolation], 1))  # not unit: normalised
    values[-1] = [0.0, 2.0, 2.0]
    mesh = PolygonMesh("/g", points, counts, quads,
                       normals=Primvar("normals", values, interpolation))
    (surface,), warnings = build_surfaces(mesh)
    assert not warnings
    assert _unit(surface.normals)
    tilted = np.isclose(surface.normals[:, 1], np.sqrt(0.5), atol=1e-5)
    assert tilted.any()
    assert interpolation == "constant" or not tilted.all()


def test_indexed_normals_and_bad_normals_repaired():
    points, counts, quads = _grid(1)
    values = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
    mesh = PolygonMesh("/g", points, counts, quads,
                       normals=Primvar("normals", values, "vertex",
                                       indices=np.array([0, 1, 0, 0])))
    (surface,), warnings = build_surfaces(mesh)
    assert any("/g" in w and "repaired" in w for w in warnings)
    assert np.allclose(surface.normals, [0, 0, 1])


def test_wrong_primvar_size_is_ignored_with_a_warning():
    points, counts, quads = _grid(1)
    mesh = PolygonMesh("/g", points, counts, quads,
                       uv_sets={"st": Primvar("st", np.zeros((2, 2)), "vertex")})
    (surface,), warnings = build_surfaces(mesh)
    assert "st" not in surface.uvs
    assert any("'st'" in w and "ignored" in w for w in warnings)


def test_flat_and_smooth_computed_normals():
    # A tent: two quads meeting at a ridge.
    points = np.array([[0, 0, 0], [1, 0, 1], [2, 0, 0], [0, 1, 0], [1, 1, 1], [2, 1, 0]], float)
    counts, quads = np.array([4, 4]), np.array([0, 1, 4, 3, 1, 2, 5, 4])
    (smooth,), _ = build_surfaces(PolygonMesh("/t", points, counts, quads))
    (flat,), _ = build_surfaces(PolygonMesh("/t", points, counts, quads, flat_normals=True))
    assert len(smooth.positions) == 6 and len(flat.positions) == 8
    ridge = smooth.positions[:, 0] == 1
    assert np.allclose(smooth.normals[ridge], [0, 0, 1], atol=1e-6)
    assert np.allclose(np.abs(flat.normals[:, 0]), np.sqrt(0.5), atol=1e-6)


def test_degenerate_and_nan_geometry_dropped_with_warning():
    points = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0], [np.nan, 0, 0]], float)
    counts = np.array([3, 3, 3])
    indices = np.array([0, 1, 2, 0, 1, 3, 0, 2, 4])  # ok, zero-area (collinear), NaN point
    (surface,), warnings = build_surfaces(PolygonMesh("/bad", points, counts, indices))
    assert len(surface.indices) == 1
    assert np.isfinite(surface.positions).all()
    assert any("/bad" in w and "degenerate" in w for w in warnings)
    assert any("/bad" in w and "NaN" in w for w in warnings)


def test_face_groups_split_into_compact_surfaces():
    points, counts, quads = _grid(2)
    groups = np.array([0, 1, 1, 0])
    surfaces, _ = build_surfaces(PolygonMesh("/g", points, counts, quads, face_groups=groups))
    assert [s.group for s in surfaces] == [0, 1]
    for s in surfaces:
        assert len(s.indices) == 4
        assert s.indices.max() == len(s.positions) - 1
        assert np.array_equal(np.unique(s.indices), np.arange(len(s.positions)))


def test_tangents_follow_u_and_fall_back_without_uvs():
    points, counts, quads = _grid(2)
    st = Primvar("st", points[:, 1::-1] / 2, "vertex")  # u runs along y
    (s,), _ = build_surfaces(PolygonMesh("/g", points, counts, quads, uv_sets={"st": st}))
    assert np.allclose(s.tangents, [0, 1, 0], atol=1e-6)
    (s,), _ = build_surfaces(PolygonMesh("/g", points, counts, quads))
    assert _unit(s.tangents)
    assert np.allclose(np.einsum("ij,ij->i", s.tangents, s.normals), 0, atol=1e-6)


def test_orthonormal_tangent_is_never_zero_or_nan():
    rng = np.random.default_rng(1)
    n = rng.normal(size=(2000, 3))
    n = np.concatenate([n, [[0, 0, -1], [0, 0, 1], [1, 0, 0], [0, 0, -1 + 1e-12]]])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    t = orthonormal_tangent(n)
    assert np.isfinite(t).all()
    assert _unit(t)
    assert np.allclose(np.einsum("ij,ij->i", t, n), 0, atol=1e-6)
    # Degenerate UVs (all equal) fall back to this frame too.
    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)
    normals = np.tile([0.0, 0.0, 1.0], (3, 1))
    t = vertex_tangents(positions, normals, np.array([[0, 1, 2]]), np.zeros((3, 2)))
    assert _unit(t)


@pytest.mark.parametrize("name, shape", [
    ("sphere", lambda: gprims.sphere(2.0)),
    ("cube", lambda: gprims.cube(2.0)),
    ("cylinder", lambda: gprims.frustum(1.0, 1.0, 3.0)),
    ("cone", lambda: gprims.frustum(1.0, 0.0, 3.0)),
    ("capsule", lambda: gprims.capsule(0.5, 2.0)),
    ("plane", lambda: gprims.plane(2.0, 4.0, "Y")),
])
def test_gprim_tessellation_normals_point_outwards(name, shape):
    surface = gprims.to_surface(*shape())
    assert len(surface.indices) > 0
    assert _unit(surface.normals) and _unit(surface.tangents)
    p = surface.positions
    a, b, c = (p[surface.indices[:, k]] for k in range(3))
    face_normal = np.cross(b - a, c - a)
    mean_vertex_normal = sum(surface.normals[surface.indices[:, k]] for k in range(3))
    assert (np.einsum("ij,ij->i", face_normal, mean_vertex_normal) > 0).all()
    if name != "plane":  # closed shapes: normals point away from the centre
        assert (np.einsum("ij,ij->i", p, surface.normals) > -1e-9).all()


def test_gprim_axis_rotates_the_shape():
    surface = gprims.to_surface(*gprims.frustum(1.0, 1.0, 4.0), axis="X")
    extent = surface.positions.max(axis=0) - surface.positions.min(axis=0)
    assert extent == pytest.approx([4.0, 2.0, 2.0], rel=1e-3)


