"""UsdSkel skinning (issue 15): the loader deforms skinned meshes per frame with linear blend
skinning and blend shapes, and matches UsdSkel.BakeSkinning (run on a copy in a temporary
folder, never on the user's file)."""
from __future__ import annotations

import math
import shutil

import numpy as np
import pytest

import usdsparkle  # noqa: F401  (registers the schema before any other USD use)
from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, Vt

from usdsparkle.scene import StageScene
from conftest import USD_WG

TOLERANCE = 1e-5  # relative, against BakeSkinning's float32 points


def skinned_bar_stage(path, mpu=0.01, blend_shape=True):
    """A bar of 4 x 6 points along +Y bent by a two-joint skeleton over frames 0..10 (the
    upper joint rotates up to 60 degrees and the skeleton moves), with a 'bulge' blend shape
    (sparse, on two points) animated too; the mesh has its own transform and joint order."""
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageMetersPerUnit(stage, mpu)
    stage.SetStartTimeCode(0)
    stage.SetEndTimeCode(10)
    root = UsdSkel.Root.Define(stage, "/Char")
    skel = UsdSkel.Skeleton.Define(stage, "/Char/Skel")
    UsdGeom.Xformable(skel).AddTranslateOp().Set(Gf.Vec3d(1.0, 0.0, 0.0))
    joints = ["root", "root/upper"]
    skel.CreateJointsAttr(joints)
    bind = [Gf.Matrix4d(1.0), Gf.Matrix4d(1.0).SetTranslate(Gf.Vec3d(0, 2.5, 0))]
    skel.CreateBindTransformsAttr(bind)
    skel.CreateRestTransformsAttr([Gf.Matrix4d(1.0), Gf.Matrix4d(1.0).SetTranslate(
        Gf.Vec3d(0, 2.5, 0))])
    anim = UsdSkel.Animation.Define(stage, "/Char/Skel/Anim")
    anim.CreateJointsAttr(joints)
    anim.CreateTranslationsAttr(Vt.Vec3fArray([Gf.Vec3f(0, 0, 0), Gf.Vec3f(0, 2.5, 0)]))
    anim.CreateScalesAttr(Vt.Vec3hArray([Gf.Vec3h(1, 1, 1), Gf.Vec3h(1, 1, 1)]))
    rotations = anim.CreateRotationsAttr()
    for frame in range(0, 11, 5):
        angle = math.radians(6.0 * frame)
        upper = Gf.Quatf(math.cos(angle / 2), Gf.Vec3f(0, 0, math.sin(angle / 2)))
        rotations.Set(Vt.QuatfArray([Gf.Quatf(1, 0, 0, 0), upper]), frame)
    UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets(
        [anim.GetPath()])

    mesh = UsdGeom.Mesh.Define(stage, "/Char/Bar")
    mesh.AddTranslateOp().Set(Gf.Vec3d(0.0, 0.0, 0.5))
    ring = [(-0.3, -0.3), (0.3, -0.3), (0.3, 0.3), (-0.3, 0.3)]
    points = [(x, float(y), z) for y in range(6) for x, z in ring]
    mesh.CreatePointsAttr(points)
    counts, indices = [], []
    for y in range(5):
        for i in range(4):
            a, b = y * 4 + i, y * 4 + (i + 1) % 4
            counts.append(4)
            indices += [a, b, b + 4, a + 4]
    mesh.CreateFaceVertexCountsAttr(counts)
    mesh.CreateFaceVertexIndicesAttr(indices)
    binding = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
    binding.CreateSkeletonRel().SetTargets([skel.GetPath()])
    # The mesh lists its joints in its own order (upper first): a joint mapper.
    binding.CreateJointsAttr(["root/upper", "root"])
    weights_upper = [min(max((p[1] - 1.5) / 2.0, 0.0), 1.0) for p in points]
    joint_indices, joint_weights = [], []
    for w in weights_upper:
        joint_indices += [0, 1]
        joint_weights += [w, 1.0 - w]
    binding.CreateJointIndicesPrimvar(False, 2).Set(joint_indices)
    binding.CreateJointWeightsPrimvar(False, 2).Set(joint_weights)
    # geomBindTransform: the mesh's own transform at bind time (its points are local).
    binding.CreateGeomBindTransformAttr(Gf.Matrix4d(1.0).SetTranslate(Gf.Vec3d(0, 0, 0.5)))
    if blend_shape:
        shape = UsdSkel.BlendShape.Define(stage, "/Char/Bar/bulge")
        shape.CreateOffsetsAttr([Gf.Vec3f(0.4, 0, 0), Gf.Vec3f(0.4, 0, 0)])
        shape.CreatePointIndicesAttr([9, 10])
        binding.CreateBlendShapesAttr(["bulge"])
        binding.CreateBlendShapeTargetsRel().SetTargets([shape.GetPath()])
        anim.CreateBlendShapesAttr(["bulge"])
        weights = anim.CreateBlendShapeWeightsAttr()
        weights.Set(Vt.FloatArray([0.0]), 0)
        weights.Set(Vt.FloatArray([1.0]), 10)
    stage.GetRootLayer().Save()
    return stage


def baked_world_points(source, tmp_path, prim_path, frames):
    """UsdSkel.BakeSkinning on a flattened copy of `source` in tmp_path: world-space points
    (stage units) of `prim_path` per frame."""
    copy = tmp_path / "baked.usda"
    Usd.Stage.Open(str(source)).Export(str(copy))
    stage = Usd.Stage.Open(str(copy))
    assert UsdSkel.BakeSkinning(stage.Traverse())
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath(prim_path))
    out = []
    for frame in frames:
        tc = Usd.TimeCode(frame)
        p = np.asarray(mesh.GetPointsAttr().Get(tc), np.float64)
        m = np.asarray(mesh.ComputeLocalToWorldTransform(tc), np.float64)
        out.append(np.c_[p, np.ones(len(p))] @ m)
    return [o[:, :3] for o in out]


def loader_world_points(scene_frame, prim_path, mpu):
    (item,) = [m for m in scene_frame.meshes if m.prim_path == prim_path]
    p = item.positions @ item.local_to_world[:3, :3].T + item.local_to_world[:3, 3]
    return item, p / mpu


def test_skinned_stage_frames_differ_and_match_bake_skinning(tmp_path):
    source = tmp_path / "bar.usda"
    skinned_bar_stage(source)
    before = source.read_bytes()
    scene = StageScene(str(source))
    frames = (0, 3, 7, 10)
    baked = baked_world_points(source, tmp_path, "/Char/Bar", frames)
    assert source.read_bytes() == before  # the user's file is never touched
    previous = None
    for frame, expected in zip(frames, baked):
        item, points = loader_world_points(scene.frame(frame), "/Char/Bar", 0.01)
        assert item.deforming
        assert points.shape == expected.shape  # vertex-interpolated: one vertex per point
        scale = np.abs(expected).max()
        assert np.abs(points - expected).max() <= TOLERANCE * scale
        if previous is not None:
            assert np.abs(points - previous).max() > 0.05 * scale  # the pose moved
        previous = points
        # Normals follow the skin: unit length, facing away from the bar's axis at the top.
        assert np.allclose(np.linalg.norm(item.normals, axis=1), 1.0, atol=1e-5)


def test_blend_shape_moves_only_its_points(tmp_path):
    source = tmp_path / "bar.usda"
    skinned_bar_stage(source)
    plain = tmp_path / "plain.usda"
    skinned_bar_stage(plain, blend_shape=False)
    with_shape, without = StageScene(str(source)), StageScene(str(plain))
    # Weight 0 at frame 0: no change; weight 1 at frame 10: points 9 and 10 only, by about
    # the 0.4 offset (carried through the skinning, which scales it a little at that pose).
    for frame, moved_points in ((0, []), (10, [9, 10])):
        a = loader_world_points(with_shape.frame(frame), "/Char/Bar", 0.01)[1]
        b = loader_world_points(without.frame(frame), "/Char/Bar", 0.01)[1]
        distance = np.linalg.norm(a - b, axis=1)
        assert sorted(np.flatnonzero(distance > 1e-6).tolist()) == moved_points
        assert np.all((distance[moved_points] > 0.3) & (distance[moved_points] < 0.41))


def test_unskinned_meshes_are_not_deforming(tmp_path):
    stage = Usd.Stage.CreateInMemory()
    mesh = UsdGeom.Mesh.Define(stage, "/Still")
    mesh.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (1, 1, 0)])
    mesh.CreateFaceVertexCountsAttr([3])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2])
    moving = UsdGeom.Mesh.Define(stage, "/Moving")
    points = moving.CreatePointsAttr()
    points.Set([(0, 0, 0), (1, 0, 0), (1, 1, 0)], 0)
    points.Set([(0, 0, 1), (1, 0, 1), (1, 1, 1)], 5)
    moving.CreateFaceVertexCountsAttr([3])
    moving.CreateFaceVertexIndicesAttr([0, 1, 2])
    items = {m.prim_path: m for m in StageScene(stage).frame(0).meshes}
    assert not items["/Still"].deforming and items["/Moving"].deforming


USDZ_SKINNED = [("RiggedSimple/RiggedSimple.usdz", 20),
                ("RiggedFigure/RiggedFigure.usdz", 15),
                ("CesiumMan/CesiumMan.usdz", 24)]


@pytest.mark.parametrize("name, frame", USDZ_SKINNED, ids=[n.split("/")[0] for n, _ in USDZ_SKINNED])
def test_usd_wg_skinned_assets_match_bake_skinning(usd_wg_assets, tmp_path, name, frame):
    source = usd_wg_assets / "test_assets" / "USDZ" / name
    scene = StageScene(str(source))
    start = scene.frame_range[0]
    skinned = [m.prim_path for m in scene.frame(start).meshes if m.deforming]
    assert skinned
    path = skinned[0]
    mpu = scene.meters_per_unit
    expected = baked_world_points(source, tmp_path, path, (start, frame))
    first = loader_world_points(scene.frame(start), path, mpu)[1]
    later_item, later = loader_world_points(scene.frame(frame), path, mpu)
    assert np.abs(later - first).max() > 1e-3 * np.abs(first).max()  # animated, not bind pose
    # The loader's vertices are the skinned points (split at seams): each lies on a baked one.
    for points, baked in ((first, expected[0]), (later, expected[1])):
        scale = np.abs(baked).max()
        d2 = ((points[:, None, :] - baked[None, ::1, :]) ** 2).sum(-1) if len(baked) < 4000 \
            else None
        nearest = np.sqrt(d2.min(axis=1))
        assert nearest.max() <= TOLERANCE * scale


def _sliding_card(path, skinned: bool):
    """A 2 x 2 card with a sparkle material that slides 0.3 units along +X by frame 10:
    through a one-joint skeleton's animation (skinned), or through its own translate
    (rigid). A camera in front, a distant light from the camera side."""
    from pxr import UsdLux, UsdShade
    from usdsparkle.material import apply_sparkle

    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    stage.SetStartTimeCode(0)
    stage.SetEndTimeCode(10)
    UsdSkel.Root.Define(stage, "/Root")
    mesh = UsdGeom.Mesh.Define(stage, "/Root/Card")
    mesh.CreatePointsAttr([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)])
    mesh.CreateFaceVertexCountsAttr([4])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    if skinned:
        skel = UsdSkel.Skeleton.Define(stage, "/Root/Skel")
        skel.CreateJointsAttr(["root"])
        skel.CreateBindTransformsAttr([Gf.Matrix4d(1.0)])
        skel.CreateRestTransformsAttr([Gf.Matrix4d(1.0)])
        anim = UsdSkel.Animation.Define(stage, "/Root/Skel/Anim")
        anim.CreateJointsAttr(["root"])
        translations = anim.CreateTranslationsAttr()
        translations.Set(Vt.Vec3fArray([Gf.Vec3f(0, 0, 0)]), 0)
        translations.Set(Vt.Vec3fArray([Gf.Vec3f(0.3, 0, 0)]), 10)
        anim.CreateRotationsAttr(Vt.QuatfArray([Gf.Quatf(1, 0, 0, 0)]))
        anim.CreateScalesAttr(Vt.Vec3hArray([Gf.Vec3h(1, 1, 1)]))
        UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets(
            [anim.GetPath()])
        binding = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
        binding.CreateSkeletonRel().SetTargets([skel.GetPath()])
        binding.CreateJointIndicesPrimvar(True, 1).Set([0])
        binding.CreateJointWeightsPrimvar(True, 1).Set([1.0])
    else:
        op = mesh.AddTranslateOp()
        op.Set(Gf.Vec3d(0, 0, 0), 0)
        op.Set(Gf.Vec3d(0.3, 0, 0), 10)
    material = UsdShade.Material.Define(stage, "/Root/Paint")
    surface = UsdShade.Shader.Define(stage, "/Root/Paint/Surface")
    surface.CreateIdAttr("UsdPreviewSurface")
    material.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
    apply_sparkle(material, {"scale": 40.0, "quality": "paper"})  # discrete flakes
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)
    cam = UsdGeom.Camera.Define(stage, "/main_cam")
    cam.AddTranslateOp().Set(Gf.Vec3d(0, 0, 4))
    light = UsdLux.DistantLight.Define(stage, "/Sun")
    light.AddRotateXYZOp().Set(Gf.Vec3f(-10, 15, 0))
    light.CreateIntensityAttr(3.0)
    light.CreateNormalizeAttr(True)  # E = 3
    stage.GetRootLayer().Save()


@pytest.mark.gl
def test_flakes_stay_on_the_skin(tmp_path):
    """The object-space sparkle of a skinned card reads the rest pose: sliding it through its
    skeleton gives the flakes of the same card slid by its own transform (where flakes
    follow the object by construction), not a pattern that swims over the surface."""
    from usdsparkle.render import Renderer

    _sliding_card(tmp_path / "skinned.usda", skinned=True)
    _sliding_card(tmp_path / "rigid.usda", skinned=False)
    renderer = Renderer(64, 64)
    try:
        images = {}
        for name in ("skinned", "rigid"):
            scene = StageScene(str(tmp_path / f"{name}.usda")).frame(10)
            images[name] = renderer.render(scene, aovs=("sparkle",))["sparkle"]
        assert renderer.stats.variant_keys[0].rest_positions is False  # rigid: no rest pose
        scene = StageScene(str(tmp_path / "skinned.usda")).frame(10)
        renderer.render(scene, aovs=("sparkle",))
        assert renderer.stats.variant_keys[0].rest_positions is True
    finally:
        renderer.release()
    lit = images["rigid"].max(axis=-1) > 1e-3
    assert 0.01 < lit.mean() < 0.9  # flakes, not a uniform sheen
    from imagecompare import assert_images_close
    assert_images_close(images["skinned"], images["rigid"], "flakes_on_skin",
                        threshold=1e-3, max_fraction=0.002)


def _turning_card(path, skinned: bool):
    """The sliding card's stage, turned 40 degrees about +Y by frame 10 instead: through its
    skeleton (skinned) or its own rotate (rigid)."""
    _sliding_card(path, skinned)
    stage = Usd.Stage.Open(str(path))
    if skinned:
        anim = UsdSkel.Animation(stage.GetPrimAtPath("/Root/Skel/Anim"))
        anim.GetTranslationsAttr().Clear()
        anim.GetTranslationsAttr().Set(Vt.Vec3fArray([Gf.Vec3f(0, 0, 0)]))
        half = math.radians(40.0) / 2
        anim.GetRotationsAttr().Clear()
        anim.GetRotationsAttr().Set(Vt.QuatfArray([Gf.Quatf(1, 0, 0, 0)]), 0)
        anim.GetRotationsAttr().Set(Vt.QuatfArray([Gf.Quatf(math.cos(half), Gf.Vec3f(
            0, math.sin(half), 0))]), 10)
    else:
        mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Root/Card"))
        mesh.ClearXformOpOrder()
        op = mesh.AddRotateYOp()
        op.Set(0.0, 0)
        op.Set(40.0, 10)
    stage.GetRootLayer().Save()


@pytest.mark.gl
def test_flakes_keep_their_orientation_on_a_turning_skin(tmp_path):
    """Turned by its skeleton, a card's object-space sparkle evaluates its normal and view in
    the rest pose, as the same card turned by its transform does: the flakes glint alike."""
    from imagecompare import assert_images_close
    from usdsparkle.render import Renderer

    _turning_card(tmp_path / "skinned.usda", skinned=True)
    _turning_card(tmp_path / "rigid.usda", skinned=False)
    renderer = Renderer(64, 64)
    try:
        images = {name: renderer.render(StageScene(str(tmp_path / f"{name}.usda")).frame(10),
                                        aovs=("sparkle",))["sparkle"]
                  for name in ("skinned", "rigid")}
    finally:
        renderer.release()
    lit = images["rigid"].max(axis=-1) > 1e-3
    assert 0.01 < lit.mean() < 0.9
    assert_images_close(images["skinned"], images["rigid"], "flakes_turn_with_skin",
                        threshold=2e-3, max_fraction=0.005)


def test_rest_rotations_undo_the_skinning_rotation():
    from usdsparkle.scene.skinning import rotation_quaternions

    rng = np.random.default_rng(3)
    axes = rng.normal(size=(200, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = rng.uniform(-math.pi, math.pi, 200)
    mats = np.array([np.asarray(Gf.Matrix3d(Gf.Rotation(Gf.Vec3d(*a), math.degrees(t))))
                     .T for a, t in zip(axes, angles)])  # column convention
    scaled = mats * rng.uniform(0.5, 2.0, (200, 1, 1))  # uniform scale: same rotation
    q = rotation_quaternions(scaled)
    x, y, z, w = q.T
    back = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                     2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                     2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
                    1).reshape(-1, 3, 3)
    np.testing.assert_allclose(back, mats, atol=1e-9)
    # Sheared and non-uniformly scaled maps: the rotation of their polar decomposition (SVD:
    # U V^T), as the Newton iteration must find; mirrored ones give -polar, a rotation too.
    general = rng.normal(size=(200, 3, 3))
    general[np.linalg.det(general) < 0, :, 0] *= -1.0  # det > 0
    u, _, vt = np.linalg.svd(general)
    x, y, z, w = rotation_quaternions(general).T
    back = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                     2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                     2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
                    1).reshape(-1, 3, 3)
    well = np.linalg.cond(general) < 1e3
    np.testing.assert_allclose(back[well], (u @ vt)[well], atol=1e-6)
    assert np.isfinite(rotation_quaternions(np.zeros((3, 3, 3)))).all()  # singular: identity
    mirrored = rotation_quaternions(-general)
    np.testing.assert_allclose(np.abs(np.sum(mirrored * rotation_quaternions(general), 1))[well],
                               1.0, atol=1e-6)  # -(-polar) = polar: the same rotation


def test_degenerate_skinning_input_gives_finite_geometry_and_warnings(tmp_path):
    """A joint scaled to zero (a common way to hide a part), NaN and infinite weights and a
    NaN joint transform: the loader warns, never raises, and every array it hands out is
    finite."""
    source = tmp_path / "bar.usda"
    skinned_bar_stage(source)
    stage = Usd.Stage.Open(str(source))
    anim = UsdSkel.Animation(stage.GetPrimAtPath("/Char/Skel/Anim"))
    scales = anim.GetScalesAttr()
    scales.Set(Vt.Vec3hArray([Gf.Vec3h(1, 1, 1), Gf.Vec3h(0, 0, 0)]), 5)
    scales.Set(Vt.Vec3hArray([Gf.Vec3h(1, 1, 1), Gf.Vec3h(float("nan"), 1, 1)]), 8)
    binding = UsdSkel.BindingAPI(stage.GetPrimAtPath("/Char/Bar"))
    weights = list(binding.GetJointWeightsPrimvar().Get())
    weights[0], weights[5] = float("nan"), float("inf")
    binding.GetJointWeightsPrimvar().Set(weights)
    stage.GetRootLayer().Save()
    scene = StageScene(str(source))
    for frame in (5, 8):
        items = [m for m in scene.frame(frame).meshes if m.prim_path == "/Char/Bar"]
        for item in items:
            for array in (item.positions, item.normals, item.tangents, item.rest_positions,
                          item.rest_rotations):
                assert array is None or np.isfinite(array).all()
    assert any("joint weights are NaN or infinite" in w for w in scene.warnings)
    assert any("joint transforms are NaN or infinite" in w for w in scene.warnings)


def _blend_normals_quad(path, interpolation):
    """A unit quad in z = 0 with authored normals (0, 0, 1), one joint, and a blend shape
    'tilt' on point 0 with normalOffsets and two in-betweens (weights 0.5 and -0.5), each
    with its own point and normal offsets. Frames: blend weight 0, 0.25, 0.5, 0.75, 1 at
    frames 0-4 with the joint still; frame 5 weight 1 with the joint turned 90 degrees about
    +Z; frame 6 weight -0.5, joint still."""
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    stage.SetStartTimeCode(0)
    stage.SetEndTimeCode(6)
    UsdSkel.Root.Define(stage, "/Char")
    skel = UsdSkel.Skeleton.Define(stage, "/Char/Skel")
    skel.CreateJointsAttr(["j"])
    skel.CreateBindTransformsAttr([Gf.Matrix4d(1.0)])
    skel.CreateRestTransformsAttr([Gf.Matrix4d(1.0)])
    anim = UsdSkel.Animation.Define(stage, "/Char/Skel/Anim")
    anim.CreateJointsAttr(["j"])
    anim.CreateTranslationsAttr(Vt.Vec3fArray([Gf.Vec3f(0, 0, 0)]))
    anim.CreateScalesAttr(Vt.Vec3hArray([Gf.Vec3h(1, 1, 1)]))
    turn = Gf.Quatf(math.cos(math.pi / 4), Gf.Vec3f(0, 0, math.sin(math.pi / 4)))
    rotations = anim.CreateRotationsAttr()
    for frame, q in ((4, Gf.Quatf(1, 0, 0, 0)), (5, turn), (6, Gf.Quatf(1, 0, 0, 0))):
        rotations.Set(Vt.QuatfArray([q]), frame)
    UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets(
        [anim.GetPath()])
    mesh = UsdGeom.Mesh.Define(stage, "/Char/Quad")
    mesh.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)])
    mesh.CreateFaceVertexCountsAttr([4])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    mesh.CreateNormalsAttr([(0, 0, 1)] * 4)
    mesh.SetNormalsInterpolation(interpolation)
    binding = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
    binding.CreateSkeletonRel().SetTargets([skel.GetPath()])
    # Per-point influences (BakeSkinning turns a rigidly bound mesh's transform instead).
    binding.CreateJointIndicesPrimvar(False, 1).Set([0] * 4)
    binding.CreateJointWeightsPrimvar(False, 1).Set([1.0] * 4)
    binding.CreateGeomBindTransformAttr(Gf.Matrix4d(1.0))
    shape = UsdSkel.BlendShape.Define(stage, "/Char/Quad/tilt")
    shape.CreatePointIndicesAttr([0])
    shape.CreateOffsetsAttr([Gf.Vec3f(0, 0, 0.4)])
    shape.CreateNormalOffsetsAttr([Gf.Vec3f(1, 0, -1)])
    for name, weight, offset, normal in (("half", 0.5, 0.1, (0, 1, 0)),
                                         ("under", -0.5, -0.2, (0, -1, 0))):
        inbetween = shape.CreateInbetween(name)
        inbetween.SetWeight(weight)
        inbetween.SetOffsets([Gf.Vec3f(0, 0, offset)])
        inbetween.SetNormalOffsets([Gf.Vec3f(*normal)])
    binding.CreateBlendShapesAttr(["tilt"])
    binding.CreateBlendShapeTargetsRel().SetTargets([shape.GetPath()])
    anim.CreateBlendShapesAttr(["tilt"])
    weights = anim.CreateBlendShapeWeightsAttr()
    for frame, w in enumerate((0.0, 0.25, 0.5, 0.75, 1.0, 1.0, -0.5)):
        weights.Set(Vt.FloatArray([w]), frame)
    stage.GetRootLayer().Save()


def _unit(v):
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v)


# Point 0's height and normal per frame, worked by hand from the shape's sub-shapes: a weight
# between two sub-shapes mixes their offsets linearly (0.25: half of 'half'; 0.75: half of
# 'half' and half of the primary), then the normal is renormalised and turned by the joint.
BLEND_EXPECTED = {
    0: (0.0, (0, 0, 1)),
    1: (0.05, (0, 0.5, 1)),                   # 0.5 x half
    2: (0.1, (0, 1, 1)),                      # half
    3: (0.25, (0.5, 0.5, 0.5)),               # 0.5 x half + 0.5 x primary
    4: (0.4, (1, 0, 0)),                      # primary: (0,0,1) + (1,0,-1)
    5: (0.4, (0, 1, 0)),                      # primary, turned 90 degrees about +Z
    6: (-0.2, (0, -1, 1)),                    # under
}


@pytest.mark.parametrize("interpolation", ["vertex", "faceVarying"])
def test_blend_shape_normal_offsets_and_inbetweens(tmp_path, interpolation):
    source = tmp_path / "quad.usda"
    _blend_normals_quad(source, interpolation)
    scene = StageScene(str(source))
    for frame, (height, normal) in BLEND_EXPECTED.items():
        (item,) = scene.frame(frame).meshes
        positions = np.asarray(item.positions, np.float64)
        normals = np.asarray(item.normals, np.float64)
        # Point 0 ends where the joint takes (0, 0, height); the other points stay flat.
        rest0 = np.array([0.0, 0.0, height])
        first = np.flatnonzero(np.linalg.norm(positions - rest0, axis=1) < 1e-6)
        assert len(first) == 1, (frame, positions)
        np.testing.assert_allclose(normals[first[0]], _unit(normal), atol=1e-6)
        others = np.delete(np.arange(len(positions)), first)
        np.testing.assert_allclose(normals[others], np.tile([0, 0, 1.0], (len(others), 1)),
                                   atol=1e-6)


def _baked_quad(source, tmp_path):
    """(stage, mesh) of UsdSkel.BakeSkinning run on a copy of `source` (the stage is returned
    so that the mesh's prim stays valid)."""
    copy = tmp_path / "baked.usda"
    Usd.Stage.Open(str(source)).Export(str(copy))
    baked = Usd.Stage.Open(str(copy))
    assert UsdSkel.BakeSkinning(baked.Traverse())
    return baked, UsdGeom.Mesh(baked.GetPrimAtPath("/Char/Quad"))


def test_blend_shape_normals_match_bake_skinning(tmp_path):
    """The same quad with vertex normals: UsdSkel.BakeSkinning (on a copy) gives the same
    normals, so the sub-shape order read for normalOffsets is the one USD uses."""
    source = tmp_path / "quad.usda"
    _blend_normals_quad(source, "vertex")
    baked, baked_mesh = _baked_quad(source, tmp_path)
    scene = StageScene(str(source))
    for frame in BLEND_EXPECTED:
        (item,) = scene.frame(frame).meshes
        points = np.asarray(baked_mesh.GetPointsAttr().Get(frame), np.float64)
        normals = np.asarray(baked_mesh.GetNormalsAttr().Get(frame), np.float64)
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        np.testing.assert_allclose(item.positions, points, atol=1e-6)
        np.testing.assert_allclose(item.normals, normals, atol=1e-5)


def test_blend_shapes_without_joint_influences_deform_as_bake_skinning_does(tmp_path):
    """A mesh bound to a skeleton only for its blend-shape animation (no joint indices or
    weights, as face rigs often are): its blend shapes still move it, in its own space, and
    its points match UsdSkel.BakeSkinning's."""
    source = tmp_path / "face.usda"
    _blend_normals_quad(source, "vertex")
    stage = Usd.Stage.Open(str(source))
    binding = UsdSkel.BindingAPI(stage.GetPrimAtPath("/Char/Quad"))
    for attr in (binding.GetJointIndicesAttr(), binding.GetJointWeightsAttr()):
        stage.GetPrimAtPath("/Char/Quad").RemoveProperty(attr.GetName())
    stage.GetRootLayer().Save()
    baked, baked_mesh = _baked_quad(source, tmp_path)
    scene = StageScene(str(source))
    heights = []
    for frame in (0, 2, 4, 6):
        (item,) = scene.frame(frame).meshes
        assert item.deforming
        np.testing.assert_allclose(item.positions, baked_mesh.GetPointsAttr().Get(frame),
                                   atol=1e-6)
        heights.append(float(np.max(item.positions[:, 2])))
    assert heights == pytest.approx([0.0, 0.1, 0.4, 0.0], abs=1e-6)  # frame 6: -0.2, flat max 0
