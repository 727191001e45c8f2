"""StageScene on crafted in-memory stages: one feature per test."""
from __future__ import annotations

import logging
import math
import time

import numpy as np
import pytest

import usdsparkle  # noqa: F401  (registers the schema before any other USD use)
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade, UsdUtils, Vt

from usdsparkle.material import apply_sparkle
from usdsparkle.scene import SceneError, StageScene, load_scene
from usdsparkle.scene.lights import DEFAULT_LIGHT_PATH, RANGE_IRRADIANCE


def new_stage(mpu=1.0, up="Y"):
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageMetersPerUnit(stage, mpu)
    UsdGeom.SetStageUpAxis(stage, up)
    return stage


def quad(stage, path, size=1.0, z=0.0, counts=(4,), indices=(0, 1, 2, 3), points=None):
    mesh = UsdGeom.Mesh.Define(stage, path)
    s = size
    mesh.CreatePointsAttr(points if points is not None else
                          [(0, 0, z), (s, 0, z), (s, s, z), (0, s, z)])
    mesh.CreateFaceVertexCountsAttr(list(counts))
    mesh.CreateFaceVertexIndicesAttr(list(indices))
    return mesh


def grid_mesh(stage, path, n=2):
    xs, ys = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="xy")
    points = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], 1).astype(float)
    i = np.arange(n)[None, :] + np.arange(n)[:, None] * (n + 1)
    quads = np.stack([i, i + 1, i + n + 2, i + n + 1], -1).reshape(-1)
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(points.astype(np.float32)))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(n * n, 4, dtype=np.int32)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(quads.astype(np.int32)))
    return mesh, points, quads


def preview_material(stage, path, **inputs):
    material = UsdShade.Material.Define(stage, path)
    shader = UsdShade.Shader.Define(stage, f"{path}/Surface")
    shader.CreateIdAttr("UsdPreviewSurface")
    for name, value in inputs.items():
        type_name = (Sdf.ValueTypeNames.Color3f if isinstance(value, tuple)
                     else Sdf.ValueTypeNames.Int if isinstance(value, int)
                     else Sdf.ValueTypeNames.Float)
        shader.CreateInput(name, type_name).Set(value)
    material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    return material, shader


def bind(prim_or_schema, material):
    prim = prim_or_schema.GetPrim() if hasattr(prim_or_schema, "GetPrim") else prim_or_schema
    UsdShade.MaterialBindingAPI.Apply(prim).Bind(material)


def tri_count(scene, path=None):
    return sum(m.triangle_count for m in scene.meshes if path is None or m.prim_path == path)


def world_points(item):
    return item.positions @ item.local_to_world[:3, :3].T + item.local_to_world[:3, 3]


# -- meshes -------------------------------------------------------------------------------

def test_quad_with_hole_and_triangulation_counts():
    stage = new_stage()
    mesh, _, _ = grid_mesh(stage, "/Grid", n=2)
    mesh.CreateHoleIndicesAttr([3])
    quad(stage, "/Poly", counts=(3, 5), indices=(0, 1, 2, 0, 1, 2, 3, 4),
         points=[(0, 0, 1), (1, 0, 1), (1.5, 1, 1), (0.5, 2, 1), (-0.5, 1, 1)])
    scene = load_scene(stage)
    assert tri_count(scene, "/Grid") == 6  # 4 quads, one a hole
    assert tri_count(scene, "/Poly") == 1 + 3
    for m in scene.meshes:
        assert m.indices.dtype == np.uint32 and m.positions.dtype == np.float64
        assert m.normals.dtype == np.float32 and m.tangents.dtype == np.float32


def test_faceVarying_indexed_st_and_displayColor():
    stage = new_stage()
    mesh, points, quads = grid_mesh(stage, "/Grid", n=2)
    api = UsdGeom.PrimvarsAPI(mesh)
    st = api.CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying)
    st.Set(Vt.Vec2fArray.FromNumpy((points[:, :2] / 2).astype(np.float32)))
    st.SetIndices(Vt.IntArray.FromNumpy(quads.astype(np.int32)))
    color = api.CreatePrimvar("displayColor", Sdf.ValueTypeNames.Color3fArray,
                              UsdGeom.Tokens.uniform)
    color.Set([(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 1)])
    (item,) = load_scene(stage).meshes
    assert item.uv_set == "st"
    assert np.allclose(item.uvs, item.positions[:, :2] / 2)
    assert item.colors.shape == (len(item.positions), 3)
    # Uniform colours split the shared vertices: 4 faces x 4 corners.
    assert len(item.positions) == 16
    for k, rgb in enumerate([(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 1)]):
        corners = item.indices[2 * k:2 * k + 2].ravel()
        assert np.allclose(item.colors[corners], rgb)


def test_indexed_vertex_normals_and_primvars_normals_win():
    stage = new_stage()
    mesh = quad(stage, "/Q")
    pv = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("normals", Sdf.ValueTypeNames.Normal3fArray,
                                                 UsdGeom.Tokens.vertex)
    pv.Set([(0, 0, -1), (0, 1, 0)])
    pv.SetIndices([1, 1, 1, 1])
    mesh.CreateNormalsAttr([(1, 0, 0)] * 4)  # overridden by primvars:normals
    (item,) = load_scene(stage).meshes
    assert np.allclose(item.normals, [0, 1, 0])
    assert np.allclose(np.einsum("ij,ij->i", item.tangents, item.normals), 0, atol=1e-6)


def test_left_handed_winding_flipped():
    stage = new_stage()
    quad(stage, "/R")
    quad(stage, "/L").CreateOrientationAttr(UsdGeom.Tokens.leftHanded)
    scene = load_scene(stage)
    normals = {m.prim_path: m.normals[0] for m in scene.meshes}
    assert normals["/R"] == pytest.approx([0, 0, 1])
    assert normals["/L"] == pytest.approx([0, 0, -1])


def test_flat_normals_for_subdivision_none():
    stage = new_stage()
    UsdGeom.Cube.Define(stage, "/unused").GetPrim().SetActive(False)
    tent = quad(stage, "/Tent", counts=(4, 4), indices=(0, 1, 4, 3, 1, 2, 5, 4),
                points=[(0, 0, 0), (1, 0, 1), (2, 0, 0), (0, 1, 0), (1, 1, 1), (2, 1, 0)])
    tent.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    (item,) = load_scene(stage).meshes
    assert len(item.positions) == 8
    assert np.allclose(np.abs(item.normals[:, 0]), math.sqrt(0.5), atol=1e-6)


def test_geom_subsets_split_into_items_with_their_materials():
    stage = new_stage()
    mesh, _, _ = grid_mesh(stage, "/Grid", n=2)
    red, _ = preview_material(stage, "/Looks/Red", diffuseColor=(1.0, 0.0, 0.0))
    blue, _ = preview_material(stage, "/Looks/Blue", diffuseColor=(0.0, 0.0, 1.0))
    grey, _ = preview_material(stage, "/Looks/Grey")
    bind(mesh, grey)
    api = UsdShade.MaterialBindingAPI(mesh.GetPrim())
    for name, faces, material in (("left", [0, 2], red), ("right", [1], blue)):
        subset = api.CreateMaterialBindSubset(name, Vt.IntArray(faces))
        bind(subset, material)
    scene = load_scene(stage)
    by_material = {m.material_path: m for m in scene.meshes}
    assert set(by_material) == {"/Looks/Red", "/Looks/Blue", "/Looks/Grey"}
    assert len(by_material["/Looks/Red"].indices) == 4
    assert len(by_material["/Looks/Blue"].indices) == 2
    assert len(by_material["/Looks/Grey"].indices) == 2  # face 3, in no subset
    assert scene.materials["/Looks/Red"].inputs["diffuseColor"] == pytest.approx((1, 0, 0))
    assert scene.materials["/Looks/Grey"].inputs["diffuseColor"] == pytest.approx((0.18,) * 3)


def test_degenerate_and_nan_points_dropped_with_warning(caplog):
    stage = new_stage()
    quad(stage, "/Bad", counts=(3, 3, 3), indices=(0, 1, 2, 0, 1, 3, 0, 2, 4),
         points=[(0, 0, 0), (1, 0, 0), (0, 1, 0), (2, 0, 0), (float("nan"), 0, 0)])
    with caplog.at_level(logging.WARNING, logger="usdsparkle.scene"):
        scene = load_scene(stage)
    (item,) = scene.meshes
    assert len(item.indices) == 1 and np.isfinite(item.positions).all()
    assert any("/Bad" in w and "degenerate" in w for w in scene.warnings)
    assert any("/Bad" in w and "NaN" in w for w in scene.warnings)
    assert any("/Bad" in r.getMessage() for r in caplog.records)


def test_broken_topology_skips_the_mesh_with_a_warning():
    stage = new_stage()
    quad(stage, "/Broken", counts=(4,), indices=(0, 1, 2))
    quad(stage, "/Fine", z=1.0)
    scene = load_scene(stage)
    assert [m.prim_path for m in scene.meshes] == ["/Fine"]
    assert any("/Broken" in w and "skipped" in w for w in scene.warnings)


def test_units_positions_and_translation_in_metres():
    stage = new_stage(mpu=0.01)
    mesh = quad(stage, "/Q", size=100.0)  # 1 m
    xf = UsdGeom.Xformable(mesh)
    xf.AddTranslateOp().Set((200.0, 0.0, 0.0))  # 2 m
    xf.AddScaleOp().Set((3.0, 3.0, 3.0))
    scene = load_scene(stage)
    (item,) = scene.meshes
    assert item.positions.max() == pytest.approx(1.0)
    assert item.local_to_world[:3, 3] == pytest.approx([2.0, 0.0, 0.0])
    assert np.diag(item.local_to_world)[:3] == pytest.approx([3.0] * 3)
    assert scene.bounds_min == pytest.approx((2.0, 0.0, 0.0))
    assert scene.bounds_max == pytest.approx((5.0, 3.0, 0.0))


def test_animated_xform_and_points_read_per_frame():
    stage = new_stage()
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(10)
    mesh = quad(stage, "/Q")
    op = UsdGeom.Xformable(mesh).AddTranslateOp()
    op.Set((0.0, 0.0, 0.0), 1)
    op.Set((10.0, 0.0, 0.0), 10)
    mesh.GetPointsAttr().Set([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)], 1)
    mesh.GetPointsAttr().Set([(0, 0, 0), (2, 0, 0), (2, 2, 0), (0, 2, 0)], 10)
    scene = StageScene(stage)
    assert scene.frame_range == (1.0, 10.0)
    first, last = scene.frame(1).meshes[0], scene.frame(10).meshes[0]
    assert first.local_to_world[0, 3] == pytest.approx(0.0)
    assert last.local_to_world[0, 3] == pytest.approx(10.0)
    assert first.positions.max() == pytest.approx(1.0)
    assert last.positions.max() == pytest.approx(2.0)
    assert scene.frame(None).time == 1.0


def test_static_geometry_is_cached_across_frames():
    stage = new_stage()
    mesh = quad(stage, "/Q")
    op = UsdGeom.Xformable(mesh).AddTranslateOp()
    op.Set((0.0, 0.0, 0.0), 0)
    op.Set((1.0, 0.0, 0.0), 1)
    scene = StageScene(stage)
    a, b = scene.frame(0).meshes[0], scene.frame(1).meshes[0]
    assert a.positions is b.positions  # same arrays, not rebuilt
    assert not np.array_equal(a.local_to_world, b.local_to_world)


def test_visibility_time_varying_and_inherited():
    stage = new_stage()
    group = UsdGeom.Xform.Define(stage, "/Group")
    quad(stage, "/Group/A")
    quad(stage, "/B", z=1.0)
    vis = group.CreateVisibilityAttr()
    vis.Set(UsdGeom.Tokens.inherited, 0)
    vis.Set(UsdGeom.Tokens.invisible, 5)
    UsdGeom.Imageable(stage.GetPrimAtPath("/B")).CreateVisibilityAttr(UsdGeom.Tokens.invisible)
    scene = StageScene(stage)
    assert [m.prim_path for m in scene.frame(0).meshes] == ["/Group/A"]
    assert scene.frame(5).meshes == []


def test_purposes_default_and_proxy_unless_render_asked():
    stage = new_stage()
    for name, purpose in (("Default", "default"), ("Render", "render"), ("Proxy", "proxy"),
                          ("Guide", "guide")):
        xform = UsdGeom.Xform.Define(stage, f"/{name}")
        xform.CreatePurposeAttr(purpose)
        quad(stage, f"/{name}/Mesh")
    shown = lambda **kw: sorted(m.prim_path for m in load_scene(stage, **kw).meshes)  # noqa: E731
    assert shown() == ["/Default/Mesh", "/Proxy/Mesh"]
    assert shown(purposes=("render",)) == ["/Default/Mesh", "/Render/Mesh"]
    assert shown(purposes=("proxy", "render", "guide")) == [
        "/Default/Mesh", "/Guide/Mesh", "/Proxy/Mesh", "/Render/Mesh"]
    with pytest.raises(ValueError, match="unknown purposes"):
        StageScene(stage, purposes=("preview",))


def test_payloads_loaded_or_not(tmp_path):
    geo = Usd.Stage.CreateNew(str(tmp_path / "geo.usda"))
    UsdGeom.Sphere.Define(geo, "/Ball")
    geo.SetDefaultPrim(geo.GetPrimAtPath("/Ball"))
    geo.Save()
    top = Usd.Stage.CreateNew(str(tmp_path / "top.usda"))
    top.DefinePrim("/Asset").GetPayloads().AddPayload("./geo.usda")
    top.Save()
    assert tri_count(load_scene(str(tmp_path / "top.usda"))) > 0
    assert load_scene(str(tmp_path / "top.usda"), load_payloads=False).meshes == []


def test_variants_as_authored():
    stage = new_stage()
    prim = UsdGeom.Xform.Define(stage, "/Asset").GetPrim()
    vset = prim.GetVariantSets().AddVariantSet("shape")
    for name in ("ball", "box"):
        vset.AddVariant(name)
        vset.SetVariantSelection(name)
        with vset.GetVariantEditContext():
            (UsdGeom.Sphere if name == "ball" else UsdGeom.Cube).Define(stage, f"/Asset/{name}")
    vset.SetVariantSelection("box")
    assert [m.prim_path for m in load_scene(stage).meshes] == ["/Asset/box"]


# -- gprims ---------------------------------------------------------------------------------

@pytest.mark.parametrize("kind, setup, extent", [
    ("Sphere", lambda p: p.GetAttribute("radius").Set(2.0), (4, 4, 4)),
    ("Cube", lambda p: p.GetAttribute("size").Set(3.0), (3, 3, 3)),
    ("Cylinder", lambda p: (p.GetAttribute("radius").Set(1.0), p.GetAttribute("height").Set(4.0),
                            p.GetAttribute("axis").Set("X")), (4, 2, 2)),
    ("Cone", lambda p: (p.GetAttribute("radius").Set(1.0), p.GetAttribute("height").Set(3.0),
                        p.GetAttribute("axis").Set("Y")), (2, 3, 2)),
    ("Capsule", lambda p: (p.GetAttribute("radius").Set(0.5), p.GetAttribute("height").Set(2.0)),
     (1, 1, 3)),
    ("Plane", lambda p: (p.GetAttribute("width").Set(2.0), p.GetAttribute("length").Set(5.0),
                         p.GetAttribute("axis").Set("Y")), (2, 0, 5)),
])
def test_gprims_tessellated_with_unit_normals_and_right_bounds(kind, setup, extent):
    stage = new_stage(mpu=0.5)
    prim = stage.DefinePrim("/Shape", kind)
    setup(prim)
    scene = load_scene(stage)
    (item,) = scene.meshes
    assert len(item.indices) > 0
    assert np.allclose(np.linalg.norm(item.normals, axis=1), 1, atol=1e-5)
    assert np.allclose(np.linalg.norm(item.tangents, axis=1), 1, atol=1e-5)
    assert item.uvs is not None and item.uvs.shape == (len(item.positions), 2)
    size = np.subtract(scene.bounds_max, scene.bounds_min)
    assert size == pytest.approx(0.5 * np.array(extent, float), rel=0.01, abs=1e-9)
    assert item.double_sided == (kind == "Plane")
    # Computed bounds agree with USD's own extent.
    ext = UsdGeom.Boundable.ComputeExtentFromPlugins(UsdGeom.Boundable(prim), Usd.TimeCode(0))
    assert np.subtract(ext[1], ext[0]) * 0.5 == pytest.approx(size, rel=0.01, abs=1e-9)


def test_gprim_display_color_and_double_sided():
    stage = new_stage()
    sphere = UsdGeom.Sphere.Define(stage, "/S")
    sphere.CreateDisplayColorAttr([(0.2, 0.4, 0.6)])
    sphere.CreateDoubleSidedAttr(True)
    (item,) = load_scene(stage).meshes
    assert item.double_sided
    assert np.allclose(item.colors, (0.2, 0.4, 0.6))


# -- instancing --------------------------------------------------------------------------

def _instancer(stage, ids=None):
    inst = UsdGeom.PointInstancer.Define(stage, "/Inst")
    UsdGeom.Xformable(inst).AddTranslateOp().Set((0.0, 100.0, 0.0))
    proto = UsdGeom.Xform.Define(stage, "/Inst/Protos/Ball")
    proto.AddTranslateOp().Set((0.0, 0.0, 5.0))  # the prototype root's own xform counts
    ball = UsdGeom.Sphere.Define(stage, "/Inst/Protos/Ball/Geo")
    ball.AddTranslateOp().Set((0.0, 1.0, 0.0))  # sub-hierarchy xform, folded in
    box = UsdGeom.Cube.Define(stage, "/Inst/Protos/Box")
    inst.CreatePrototypesRel().SetTargets([proto.GetPath(), box.GetPath()])
    inst.CreatePositionsAttr([(i * 10.0, 0, 0) for i in range(5)])
    inst.CreateProtoIndicesAttr([0, 1, 0, 0, 1])
    return inst


def test_point_instancer_counts_and_transforms():
    stage = new_stage()
    inst = _instancer(stage)
    inst.CreateInvisibleIdsAttr([3])
    scene = load_scene(stage)
    by_path = {m.prim_path: m for m in scene.meshes}
    assert set(by_path) == {"/Inst/Protos/Ball/Geo", "/Inst/Protos/Box"}  # protos not in place
    ball, box = by_path["/Inst/Protos/Ball/Geo"], by_path["/Inst/Protos/Box"]
    assert ball.instance_transforms.shape == (2, 4, 4)  # ids 0 and 2 (3 is invisible)
    assert box.instance_transforms.shape == (2, 4, 4)
    assert ball.local_to_world[:3, 3] == pytest.approx([0, 100, 0])
    assert sorted(ball.instance_transforms[:, 0, 3]) == pytest.approx([0.0, 20.0])
    assert ball.instance_transforms[0, :3, 3] == pytest.approx([0.0, 1.0, 5.0])
    assert box.instance_transforms[:, 2, 3] == pytest.approx([0.0, 0.0])
    assert ball.triangle_count == 2 * len(ball.indices)
    assert scene.bounds_max[1] == pytest.approx(102.0)


def test_nested_point_instancers_multiply_out():
    stage = new_stage()
    inner = UsdGeom.PointInstancer.Define(stage, "/Outer/Protos/Row")
    UsdGeom.Cube.Define(stage, "/Outer/Protos/Row/Protos/Box")
    inner.CreatePrototypesRel().SetTargets(["/Outer/Protos/Row/Protos/Box"])
    inner.CreatePositionsAttr([(0, 0, 0), (0, 2, 0), (0, 4, 0)])
    inner.CreateProtoIndicesAttr([0, 0, 0])
    outer = UsdGeom.PointInstancer.Define(stage, "/Outer")
    outer.CreatePrototypesRel().SetTargets(["/Outer/Protos/Row"])
    outer.CreatePositionsAttr([(0, 0, 0), (5, 0, 0)])
    outer.CreateProtoIndicesAttr([0, 0])
    (item,) = load_scene(stage).meshes
    assert item.instance_transforms.shape == (6, 4, 4)
    offsets = sorted(map(tuple, item.instance_transforms[:, :2, 3]))
    assert offsets == [(0, 0), (0, 2), (0, 4), (5, 0), (5, 2), (5, 4)]


def test_native_instances_share_prototype_geometry():
    stage = new_stage()
    stage.CreateClassPrim("/Src")  # abstract: drawn only through the instances
    UsdGeom.Sphere.Define(stage, "/Src/Ball")
    for i in range(3):
        prim = stage.DefinePrim(f"/I{i}", "Xform")
        prim.GetReferences().AddInternalReference("/Src")
        prim.SetInstanceable(True)
        UsdGeom.Xformable(prim).AddTranslateOp().Set((3.0 * i, 0.0, 0.0))
    scene = load_scene(stage)
    assert [m.prim_path for m in scene.meshes] == ["/I0/Ball", "/I1/Ball", "/I2/Ball"]
    assert scene.meshes[0].positions is scene.meshes[2].positions
    assert [m.local_to_world[0, 3] for m in scene.meshes] == pytest.approx([0.0, 3.0, 6.0])


# -- cameras -------------------------------------------------------------------------------

@pytest.mark.parametrize("mpu", [0.01, 1.0])
def test_camera_lens_units_follow_meters_per_unit(mpu):
    stage = new_stage(mpu=mpu)
    cam = UsdGeom.Camera.Define(stage, "/main_cam")
    cam.CreateFocalLengthAttr(50.0)
    cam.CreateHorizontalApertureAttr(36.0)
    cam.CreateVerticalApertureAttr(24.0)
    cam.CreateHorizontalApertureOffsetAttr(1.0)
    cam.CreateClippingRangeAttr(Gf.Vec2f(1.0, 1000.0))
    cam.AddTranslateOp().Set((0.0, 0.0, 100.0))
    c = load_scene(stage).camera
    assert c.prim_path == "/main_cam"
    assert c.focal_length == pytest.approx(50.0 * 0.1 * mpu)
    assert c.horizontal_aperture == pytest.approx(36.0 * 0.1 * mpu)
    assert c.vertical_aperture == pytest.approx(24.0 * 0.1 * mpu)
    assert c.horizontal_aperture_offset == pytest.approx(0.1 * mpu)
    assert (c.near, c.far) == pytest.approx((mpu, 1000.0 * mpu))
    assert c.position == pytest.approx([0.0, 0.0, 100.0 * mpu])
    if mpu == 0.01:
        assert c.focal_length == pytest.approx(0.050)  # millimetres at centimetre units


def test_camera_choice_primary_name_path_and_errors():
    stage = new_stage()
    UsdGeom.Camera.Define(stage, "/A/first")
    UsdGeom.Camera.Define(stage, "/B/" + UsdUtils.GetPrimaryCameraName())
    UsdGeom.Xform.Define(stage, "/NotCam")
    assert StageScene(stage).camera_path == "/B/main_cam"
    assert StageScene(stage, camera="first").camera_path == "/A/first"
    assert StageScene(stage, camera="/A/first").camera_path == "/A/first"
    for bad in ("/Nope", "nope", "/NotCam"):
        with pytest.raises(SceneError) as info:
            StageScene(stage, camera=bad)
        assert "/A/first" in str(info.value)  # lists the cameras there are


def test_without_main_cam_the_stage_is_framed_as_usdrecord_does():
    """usdrecord without --camera looks for `main_cam` and otherwise frames the stage
    (usdAppUtils' framing camera), whatever other cameras there are: so does the loader, and
    it says which cameras it did not use and how to pick one."""
    stage = new_stage()
    UsdGeom.Cube.Define(stage, "/Box")
    UsdGeom.Camera.Define(stage, "/Rig/shot_cam").AddTranslateOp().Set((0.0, 0.0, 50.0))
    scene = StageScene(stage)
    assert scene.camera_path is None
    frame = scene.frame(0)
    assert frame.camera.prim_path is None
    (note,) = [w for w in frame.warnings if "main_cam" in w]
    assert "/Rig/shot_cam" in note and "--camera /Rig/shot_cam" in note
    assert StageScene(stage, camera="shot_cam").frame(0).camera.prim_path == "/Rig/shot_cam"
    # validate does not report it: the asset is fine, render just frames it by default.
    from usdsparkle.validation.render_rules import check_render_readiness
    from pxr import UsdValidation
    found = check_render_readiness(stage, UsdValidation.ValidationTimeRange())
    assert not [p for p in found if "main_cam" in str(p)]
    # A stage with no camera at all is framed without a word about cameras.
    bare = new_stage()
    UsdGeom.Cube.Define(bare, "/Box")
    assert not [w for w in StageScene(bare).frame(0).warnings if "camera" in w]


def test_animated_camera_and_rigid_matrix():
    stage = new_stage()
    cam = UsdGeom.Camera.Define(stage, "/main_cam")
    cam.AddTranslateOp().Set((0.0, 0.0, 0.0), 0)
    cam.GetPrim().GetAttribute("xformOp:translate").Set((0.0, 0.0, 8.0), 4)
    cam.AddScaleOp().Set((2.0, 2.0, 2.0))
    cam.CreateFocalLengthAttr().Set(20.0, 0)
    cam.GetFocalLengthAttr().Set(40.0, 4)
    scene = StageScene(stage)
    a, b = scene.frame(0).camera, scene.frame(4).camera
    assert b.position == pytest.approx([0, 0, 8])
    assert b.focal_length == pytest.approx(2 * a.focal_length)
    assert np.allclose(b.camera_to_world[:3, :3], np.eye(3))  # scale removed


def test_orthographic_camera():
    stage = new_stage(mpu=0.01)
    cam = UsdGeom.Camera.Define(stage, "/main_cam")
    cam.CreateProjectionAttr(UsdGeom.Tokens.orthographic)
    cam.CreateHorizontalApertureAttr(1000.0)
    camera = load_scene(stage).camera
    assert camera.projection == "orthographic"
    assert camera.horizontal_aperture == pytest.approx(1.0)


def _project(camera, points):
    """NDC x, y in [-1, 1] inside the aperture, for a perspective camera."""
    view = np.linalg.inv(camera.camera_to_world)
    p = points @ view[:3, :3].T + view[:3, 3]
    depth = -p[:, 2]
    assert (depth > camera.near).all() and (depth < camera.far).all()
    x = p[:, 0] / depth * camera.focal_length / (0.5 * camera.horizontal_aperture)
    y = p[:, 1] / depth * camera.focal_length / (0.5 * camera.vertical_aperture)
    return x, y


@pytest.mark.parametrize("up", ["Y", "Z"])
def test_no_camera_frames_the_bounds(up):
    stage = new_stage(up=up)
    cube = UsdGeom.Cube.Define(stage, "/Box")
    cube.AddTranslateOp().Set((5.0, -3.0, 20.0))
    cube.AddScaleOp().Set((4.0, 1.0, 2.0))
    scene = load_scene(stage)
    camera = scene.camera
    assert camera.prim_path is None and camera.focal_length == pytest.approx(0.05)
    lo, hi = scene.bounds_min, scene.bounds_max
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])])
    x, y = _project(camera, corners)
    assert (np.abs(x) <= 1).all() and (np.abs(y) <= 1).all()
    # A three-quarter view without roll: the image's x axis is level, its y axis points up,
    # and the camera looks down at the box from the front and a side.
    world_up = np.array([0, 1, 0] if up == "Y" else [0, 0, 1], float)
    right, image_up, back = (camera.camera_to_world[:3, i] for i in range(3))
    assert float(right @ world_up) == pytest.approx(0.0, abs=1e-12)
    assert float(image_up @ world_up) > 0.5
    assert float(back @ world_up) > 0.1  # above the box, looking down
    front = np.array([0, 0, 1] if up == "Y" else [0, -1, 0], float)
    assert 0.1 < float(back @ front) < 0.99 and float(back @ [1, 0, 0]) > 0.1


# -- lights --------------------------------------------------------------------------------

def _light(stage, kind, path="/L", **values):
    light = getattr(UsdLux, kind).Define(stage, path)
    for name, value in values.items():
        attr = getattr(light, f"Create{name[0].upper()}{name[1:]}Attr")
        attr(value)
    return light


def test_sphere_light_radiance_normalize_and_exposure():
    stage = new_stage(mpu=0.01)
    light = _light(stage, "SphereLight", intensity=10.0, exposure=2.0, radius=50.0,
                   color=Gf.Vec3f(1.0, 0.5, 0.25))
    UsdGeom.Xformable(light).AddTranslateOp().Set((0.0, 300.0, 0.0))
    (data,) = load_scene(stage).lights
    assert data.kind == "sphere"
    assert data.radiance == pytest.approx((40.0, 20.0, 10.0))
    assert data.radius == pytest.approx(0.5)
    assert data.position == pytest.approx((0.0, 3.0, 0.0))
    assert data.range == pytest.approx(0.5 * math.sqrt(math.pi * 40.0 / RANGE_IRRADIANCE))
    light.CreateNormalizeAttr(True)
    UsdGeom.Xformable(light).AddScaleOp().Set((2.0, 2.0, 2.0))
    (data,) = load_scene(stage).lights
    assert data.radius == pytest.approx(1.0)
    assert data.radiance[0] == pytest.approx(40.0 / (4 * math.pi * 1.0 ** 2))
    light.CreateTreatAsPointAttr(True)
    assert load_scene(stage).lights[0].kind == "point"


def test_distant_light_direction_and_normalize():
    stage = new_stage()
    light = _light(stage, "DistantLight", angle=10.0)
    UsdGeom.Xformable(light).AddRotateXOp().Set(-90.0)  # -Z turns to -Y: straight down
    (data,) = load_scene(stage).lights
    assert data.kind == "distant"
    assert data.radiance == pytest.approx((50000.0,) * 3)  # UsdLux fallback intensity
    assert data.direction == pytest.approx((0.0, -1.0, 0.0), abs=1e-9)
    assert math.isinf(data.range)
    light.CreateNormalizeAttr(True)
    (data,) = load_scene(stage).lights
    solid = 2 * math.pi * (1 - math.cos(math.radians(5.0)))
    assert data.radiance[0] * solid == pytest.approx(50000.0)


def test_rect_and_disk_lights_sizes_axes_and_area():
    stage = new_stage(mpu=0.1)
    rect = _light(stage, "RectLight", "/Rect", width=20.0, height=10.0, normalize=True,
                  intensity=8.0)
    xf = UsdGeom.Xformable(rect)
    xf.AddRotateZOp().Set(90.0)
    xf.AddScaleOp().Set((1.0, 3.0, 1.0))
    _light(stage, "DiskLight", "/Disk", radius=10.0, intensity=2.0, normalize=True)
    lights = {l.prim_path: l for l in load_scene(stage).lights}
    r, d = lights["/Rect"], lights["/Disk"]
    assert (r.width, r.height) == pytest.approx((2.0, 3.0))
    assert r.axis_u == pytest.approx((0.0, 1.0, 0.0), abs=1e-9)
    assert r.axis_v == pytest.approx((-1.0, 0.0, 0.0), abs=1e-9)
    assert r.direction == pytest.approx((0.0, 0.0, -1.0), abs=1e-9)
    assert r.radiance[0] == pytest.approx(8.0 / 6.0)
    assert d.kind == "disk" and d.radius == pytest.approx(1.0)
    assert d.radiance[0] == pytest.approx(2.0 / math.pi)
    assert d.range == pytest.approx(math.sqrt(2.0 / RANGE_IRRADIANCE))


def test_dome_cylinder_and_color_temperature():
    stage = new_stage()
    dome = _light(stage, "DomeLight", "/Dome", intensity=0.5)
    dome.CreateTextureFileAttr(Sdf.AssetPath("missing_env.exr"))
    cyl = _light(stage, "CylinderLight", "/Cyl", radius=0.1, length=2.0)
    cyl.CreateEnableColorTemperatureAttr(True)
    cyl.CreateColorTemperatureAttr(6500.0)
    scene = load_scene(stage)
    lights = {l.prim_path: l for l in scene.lights}
    assert lights["/Dome"].kind == "dome" and lights["/Dome"].texture_file is None
    assert any("missing_env.exr" in w for w in scene.warnings)
    cylinder = lights["/Cyl"]
    assert cylinder.kind == "sphere"
    assert any("/Cyl" in w and "approximated" in w for w in scene.warnings)
    assert cylinder.radiance == pytest.approx((1.0, 1.0, 1.0), abs=0.06)
    cyl.GetColorTemperatureAttr().Set(2500.0)
    r, g, b = {l.prim_path: l for l in load_scene(stage).lights}["/Cyl"].radiance
    assert r > g > b
    # The tint is UsdLux's own table (what Storm draws), not a second blackbody model.
    from pxr import UsdLux
    expected = np.asarray(UsdLux.BlackbodyTemperatureAsRgb(2500.0))
    assert np.array([r, g, b]) / (r + g + b) == pytest.approx(expected / expected.sum(), rel=1e-6)


def test_default_camera_light_is_a_unit_headlight():
    stage = new_stage()
    UsdGeom.Sphere.Define(stage, "/Ball")
    scene = load_scene(stage)
    (light,) = scene.lights
    assert light.prim_path == DEFAULT_LIGHT_PATH and light.kind == "distant"
    # Along the camera's viewing axis (its -Z), unit irradiance at any distance.
    forward = -scene.camera.camera_to_world[:3, 2]
    assert light.direction == pytest.approx(tuple(forward / np.linalg.norm(forward)))
    assert light.angle == 0.0 and light.radiance == pytest.approx((1.0, 1.0, 1.0))


def test_invisible_light_is_skipped():
    stage = new_stage()
    _light(stage, "DistantLight", "/Sun")
    light = _light(stage, "SphereLight", "/Bulb", radius=1.0)
    light.CreateVisibilityAttr(UsdGeom.Tokens.invisible)
    assert [l.prim_path for l in load_scene(stage).lights] == ["/Sun"]


# -- materials -----------------------------------------------------------------------------

def _texture(stage, path, file, st_reader=None, **inputs):
    tex = UsdShade.Shader.Define(stage, path)
    tex.CreateIdAttr("UsdUVTexture")
    tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(file)
    for name, value in inputs.items():
        type_name = (Sdf.ValueTypeNames.Float4 if isinstance(value, tuple)
                     else Sdf.ValueTypeNames.Token)
        tex.CreateInput(name, type_name).Set(value)
    if st_reader is not None:
        tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(st_reader)
    return tex


def test_preview_surface_inputs_and_interface_connections():
    stage = new_stage()
    mesh = quad(stage, "/Q")
    material, shader = preview_material(stage, "/M", roughness=0.25, metallic=1.0,
                                        useSpecularWorkflow=1, opacity=0.5, ior=1.33,
                                        clearcoat=1.0)
    public = material.CreateInput("tint", Sdf.ValueTypeNames.Color3f)
    public.Set((0.1, 0.2, 0.3))
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(public)
    bind(mesh, material)
    data = load_scene(stage).materials["/M"]
    assert data.inputs["diffuseColor"] == pytest.approx((0.1, 0.2, 0.3))
    assert data.inputs["roughness"] == pytest.approx(0.25)
    assert data.inputs["metallic"] == pytest.approx(1.0)
    assert data.inputs["useSpecularWorkflow"] == 1
    assert data.inputs["ior"] == pytest.approx(1.33)
    assert data.inputs["clearcoatRoughness"] == pytest.approx(0.01)  # fallback
    assert data.inputs["occlusion"] == pytest.approx(1.0)
    assert data.sparkle is None


def test_texture_refs_outputs_transform2d_and_uv_set(tmp_path):
    image = tmp_path / "albedo.png"
    image.write_bytes(b"not really a png")
    stage = Usd.Stage.CreateNew(str(tmp_path / "scene.usda"))
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    mesh, points, _ = grid_mesh(stage, "/Grid", n=1)
    uv = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("myUV", Sdf.ValueTypeNames.TexCoord2fArray,
                                                 UsdGeom.Tokens.vertex)
    uv.Set(Vt.Vec2fArray.FromNumpy(points[:, :2].astype(np.float32)))
    UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray,
                                            UsdGeom.Tokens.vertex).Set([(0.5, 0.5)] * 4)
    material, shader = preview_material(stage, "/M")
    name_input = material.CreateInput("stName", Sdf.ValueTypeNames.Token)
    name_input.Set("myUV")
    reader = UsdShade.Shader.Define(stage, "/M/Reader")
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.Token).ConnectToSource(name_input)
    reader_out = reader.CreateOutput("result", Sdf.ValueTypeNames.Float2)
    xform2d = UsdShade.Shader.Define(stage, "/M/Place")
    xform2d.CreateIdAttr("UsdTransform2d")
    xform2d.CreateInput("in", Sdf.ValueTypeNames.Float2).ConnectToSource(reader_out)
    xform2d.CreateInput("scale", Sdf.ValueTypeNames.Float2).Set((2.0, 3.0))
    xform2d.CreateInput("rotation", Sdf.ValueTypeNames.Float).Set(45.0)
    xform2d.CreateInput("translation", Sdf.ValueTypeNames.Float2).Set((0.1, 0.2))
    place_out = xform2d.CreateOutput("result", Sdf.ValueTypeNames.Float2)
    tex = _texture(stage, "/M/Albedo", "./albedo.png", place_out, sourceColorSpace="sRGB",
                   wrapS="repeat", wrapT="mirror", scale=(2.0, 2.0, 2.0, 1.0),
                   bias=(-1.0, -1.0, -1.0, 0.0), fallback=(0.5, 0.5, 0.5, 1.0))
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
        tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3))
    shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).ConnectToSource(
        tex.CreateOutput("g", Sdf.ValueTypeNames.Float))
    missing = _texture(stage, "/M/Gone", "./gone.png", fallback=(0.0, 0.7, 0.0, 1.0))
    shader.CreateInput("metallic", Sdf.ValueTypeNames.Float).ConnectToSource(
        missing.CreateOutput("g", Sdf.ValueTypeNames.Float))
    bind(mesh, material)
    scene = load_scene(stage)
    data = scene.materials["/M"]
    ref = data.textures["diffuseColor"]
    assert ref.file == str(image)
    assert ref.output == "rgb" and data.textures["roughness"].output == "g"
    assert (ref.color_space, ref.wrap_s, ref.wrap_t) == ("sRGB", "repeat", "mirror")
    assert ref.scale == (2.0, 2.0, 2.0, 1.0) and ref.bias == (-1.0, -1.0, -1.0, 0.0)
    assert ref.fallback == (0.5, 0.5, 0.5, 1.0)
    assert ref.st_scale == (2.0, 3.0) and ref.st_rotation == 45.0
    assert ref.st_translation == pytest.approx((0.1, 0.2))
    assert ref.uv_set == "myUV"
    # The missing texture falls back to its fallback's g channel, with a warning.
    assert "metallic" not in data.textures
    assert data.inputs["metallic"] == pytest.approx(0.7)
    assert any("gone.png" in w for w in scene.warnings)
    (item,) = scene.meshes
    assert item.uv_set == "myUV"
    assert np.allclose(item.uvs, item.positions[:, :2])


def test_texture_inside_usdz_is_extracted(tmp_path):
    (tmp_path / "tex.png").write_bytes(b"\x89PNG fake image bytes")
    stage = Usd.Stage.CreateNew(str(tmp_path / "asset.usdc"))
    mesh = quad(stage, "/Q")
    material, shader = preview_material(stage, "/Q/M")
    tex = _texture(stage, "/Q/M/T", "tex.png")
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
        tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3))
    # st read from the mesh, so the texture stays a texture (not a constant).
    reader = UsdShade.Shader.Define(stage, "/Q/M/St")
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.Token).Set("st")
    tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(
        reader.CreateOutput("result", Sdf.ValueTypeNames.Float2))
    bind(mesh, material)
    stage.SetDefaultPrim(mesh.GetPrim())
    stage.Save()
    package = tmp_path / "asset.usdz"
    assert UsdUtils.CreateNewUsdzPackage(Sdf.AssetPath(str(tmp_path / "asset.usdc")),
                                         str(package))
    (tmp_path / "tex.png").unlink()
    data = load_scene(str(package)).materials["/Q/M"]
    extracted = data.textures["diffuseColor"].file
    assert "[" not in extracted
    with open(extracted, "rb") as handle:
        assert handle.read() == b"\x89PNG fake image bytes"


def test_non_preview_material_falls_back_to_display_color():
    # (MaterialX networks are read since issue 16: tests/test_mtlx_scene.py; a RenderMan-only
    # material still falls back.)
    stage = new_stage()
    mesh = quad(stage, "/Q")
    mesh.CreateDisplayColorAttr([(0.9, 0.1, 0.1)])
    material = UsdShade.Material.Define(stage, "/RiOnly")
    shader = UsdShade.Shader.Define(stage, "/RiOnly/Pxr")
    shader.CreateIdAttr("PxrSurface")
    material.CreateSurfaceOutput("ri").ConnectToSource(shader.ConnectableAPI(), "out")
    bind(mesh, material)
    scene = load_scene(stage)
    (item,) = scene.meshes
    assert item.material_path is None and scene.materials == {}
    assert np.allclose(item.colors, (0.9, 0.1, 0.1))
    assert any("/RiOnly" in w and "ri" in w for w in scene.warnings)


def test_displacement_warned_and_primvar_reader_recorded():
    stage = new_stage()
    mesh = quad(stage, "/Q")
    material, shader = preview_material(stage, "/M", displacement=0.2)
    reader = UsdShade.Shader.Define(stage, "/M/Color")
    reader.CreateIdAttr("UsdPrimvarReader_float3")
    reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set("displayColor")
    reader.CreateInput("fallback", Sdf.ValueTypeNames.Float3).Set((0.3, 0.3, 0.3))
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
        reader.CreateOutput("result", Sdf.ValueTypeNames.Float3))
    bind(mesh, material)
    scene = load_scene(stage)
    data = scene.materials["/M"]
    assert data.primvar_inputs == {"diffuseColor": "displayColor"}
    assert data.inputs["diffuseColor"] == pytest.approx((0.3, 0.3, 0.3))
    assert any("/M" in w and "displacement" in w for w in scene.warnings)


def test_sparkle_params_per_time_and_bad_value_is_scene_error():
    stage = new_stage()
    mesh = quad(stage, "/Q")
    material, _ = preview_material(stage, "/M")
    apply_sparkle(material, {"scale": 50.0}, time=0)
    apply_sparkle(material, {"scale": 90.0}, time=10)
    bind(mesh, material)
    scene = StageScene(stage)
    assert scene.frame(0).materials["/M"].sparkle.scale == pytest.approx(50.0)
    assert scene.frame(10).materials["/M"].sparkle.scale == pytest.approx(90.0)
    material.CreateInput("sparkle:roughnessX", Sdf.ValueTypeNames.Float).Set(-1.0)
    with pytest.raises(SceneError) as info:
        scene.frame(0)
    assert info.value.prim == "/M"
    assert info.value.attribute == "inputs:sparkle:roughnessX"
    assert info.value.file
    assert "roughnessX" in str(info.value)


# -- opening -------------------------------------------------------------------------------

def test_unreadable_files_are_scene_errors(tmp_path):
    with pytest.raises(SceneError) as info:
        StageScene(str(tmp_path / "absent.usda"))
    assert info.value.file.endswith("absent.usda")
    broken = tmp_path / "broken.usda"
    broken.write_text("#usda 1.0\ndef Xform \"A\" {\n  this is not usd\n")
    with pytest.raises(SceneError, match="broken.usda"):
        StageScene(str(broken))


def test_missing_reference_is_a_warning_not_an_error():
    stage = new_stage()
    stage.DefinePrim("/Ref").GetReferences().AddReference("./does_not_exist.usda")
    quad(stage, "/Q")
    scene = load_scene(stage)
    assert len(scene.meshes) == 1
    assert any("does_not_exist.usda" in w for w in scene.warnings)


def test_400k_face_stage_loads():
    stage = new_stage()
    n = 633  # 400,689 quads
    mesh, points, quads = grid_mesh(stage, "/Big", n=n)
    uv = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray,
                                                 UsdGeom.Tokens.faceVarying)
    uv.Set(Vt.Vec2fArray.FromNumpy((points[quads][:, :2] / n).astype(np.float32)))
    start = time.perf_counter()
    scene = load_scene(stage)
    print(f"\n400k-face stage: {scene.triangle_count} triangles loaded in "
          f"{time.perf_counter() - start:.2f} s")
    assert scene.triangle_count == 2 * n * n
    (item,) = scene.meshes
    assert item.uvs.shape == (len(item.positions), 2)
    assert np.isfinite(item.tangents).all()
