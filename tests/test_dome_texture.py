"""DomeLight textures: image-based lighting (scene/environment.py, shaders/environment.glsl)
for the UsdPreviewSurface and MaterialX paths and the sparkle's dome term, against an
untextured dome, analytic environments, and the float64 reference."""
from __future__ import annotations

import math

import numpy as np
import OpenImageIO as oiio
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade

from usdsparkle.scene import StageScene
from usdsparkle.scene import environment as env

SIZE = (64, 48)
C3 = Sdf.ValueTypeNames.Color3f
F = Sdf.ValueTypeNames.Float
I = Sdf.ValueTypeNames.Int


def relative_l1(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).sum() / max(np.abs(b).sum(), 1e-30))


def write_exr(path, image: np.ndarray) -> str:
    h, w = image.shape[:2]
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), oiio.ImageSpec(w, h, 3, oiio.FLOAT))
    out.write_image(np.ascontiguousarray(image, np.float32))
    out.close()
    return str(path)


def spot_image(direction, radiance=400.0, height=32) -> np.ndarray:
    """A black latlong image with a bright spot of about 6 degrees around `direction` (the
    dome's frame)."""
    d = env.latlong_directions(height, 2 * height)
    cos = d @ (np.asarray(direction, float) / np.linalg.norm(direction))
    return np.repeat(np.where(cos > math.cos(math.radians(6.0)), radiance, 0.0)[..., None], 3, -1)


def _stage(texture=None, rotate_y=0.0, mtlx=False, sparkle=False, diffuse_only=False,
           intensity=0.5) -> Usd.Stage:
    """A unit sphere at the origin seen from +Z, lit by one dome (metres, Y up)."""
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.Sphere.Define(stage, "/World/ball").CreateRadiusAttr(1.0)
    cam = UsdGeom.Camera.Define(stage, "/World/main_cam")
    cam.AddTranslateOp().Set(Gf.Vec3d(0, 0, 4.5))
    cam.CreateFocalLengthAttr(50.0)
    cam.CreateHorizontalApertureAttr(36.0)
    cam.CreateVerticalApertureAttr(27.0)
    dome = UsdLux.DomeLight.Define(stage, "/World/sky")
    dome.CreateIntensityAttr(intensity)
    if rotate_y:
        dome.AddRotateYOp().Set(rotate_y)
    if texture is not None:
        dome.CreateTextureFileAttr(texture)
    material = UsdShade.Material.Define(stage, "/M")
    shader = UsdShade.Shader.Define(stage, "/M/surface")
    if mtlx == "standard_surface":  # Lambert: specular off
        shader.SetShaderId("ND_standard_surface_surfaceshader")
        shader.CreateInput("base", F).Set(1.0)
        shader.CreateInput("base_color", C3).Set(Gf.Vec3f(0.6, 0.3, 0.2))
        shader.CreateInput("specular", F).Set(0.0)
    else:
        shader.SetShaderId("ND_UsdPreviewSurface_surfaceshader" if mtlx else "UsdPreviewSurface")
        shader.CreateInput("diffuseColor", C3).Set(Gf.Vec3f(0.6, 0.3, 0.2))
        shader.CreateInput("roughness", F).Set(0.3)
    if diffuse_only:
        shader.CreateInput("useSpecularWorkflow", I).Set(1)
        shader.CreateInput("specularColor", C3).Set(Gf.Vec3f(0.0))
    if mtlx:
        material.CreateSurfaceOutput("mtlx").ConnectToSource(shader.ConnectableAPI(), "out")
    else:
        material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    if sparkle:
        from usdsparkle.material import apply_sparkle
        from usdsparkle.core.params import SparkleParams
        apply_sparkle(material, SparkleParams(scale=60.0, intensity=2.0))
    UsdShade.MaterialBindingAPI.Apply(stage.GetPrimAtPath("/World/ball")).Bind(material)
    return stage


# ------------------------------------------------------------------ the maps (numpy)
def test_irradiance_of_an_analytic_environment():
    """L(d) = 1 + d.y has E(N) = pi (1 + 2/3 N.y) (cosine convolution of bands 0 and 1)."""
    d = env.latlong_directions(env.BASE_HEIGHT, env.BASE_WIDTH)
    maps = env.build_environment(np.repeat(1.0 + d[..., 1:2], 3, -1))
    n = env.latlong_directions(env.IRRADIANCE_HEIGHT, env.IRRADIANCE_WIDTH)
    expected = 1.0 + (2.0 / 3.0) * n[..., 1]
    assert np.abs(maps.irradiance[..., 0] - expected).max() <= 2e-3
    # A constant environment: every level and the irradiance are that constant.
    flat = env.build_environment(np.full((env.BASE_HEIGHT, env.BASE_WIDTH, 3), 0.7))
    assert all(np.abs(level - 0.7).max() <= 1e-6 for level in flat.radiance)
    assert np.abs(flat.irradiance - 0.7).max() <= 1e-6


def test_irradiance_of_a_small_bright_source_is_its_power_times_the_cosine():
    """A spot of solid angle w and radiance L around direction s: E(N) ~ L w max(N.s, 0)."""
    s = np.array([0.6, 0.48, -0.64])
    image = spot_image(s, radiance=1.0, height=env.BASE_HEIGHT)
    h, w = image.shape[:2]
    power = float((image[..., 0] * env.texel_solid_angles(h, w)).sum())
    maps = env.build_environment(image)
    n = env.latlong_directions(env.IRRADIANCE_HEIGHT, env.IRRADIANCE_WIDTH)
    expected = power * np.maximum(n @ s, 0.0) / math.pi
    assert np.abs(maps.irradiance[..., 0] - expected).max() <= 0.03 * expected.max()


def test_prefiltered_levels_blur_more_with_roughness_and_stay_centred():
    image = spot_image((1.0, 0.0, 0.0), radiance=1.0, height=env.BASE_HEIGHT)
    maps = env.build_environment(image)
    peaks = [float(level.max()) for level in maps.radiance]
    assert peaks == sorted(peaks, reverse=True) and peaks[-1] < 0.2 * peaks[0]
    # The brightest texel of every level is the one nearest +X (8x4 at the last level).
    for level in maps.radiance:
        h, w = level.shape[:2]
        row, col = np.unravel_index(np.argmax(level[..., 0]), (h, w))
        assert env.latlong_directions(h, w)[row, col] @ np.array([1.0, 0.0, 0.0]) > 0.85


def test_latlong_layout_is_openexr():
    """Longitude 0 is +Z (u = 0.5), +pi/2 is +X (u = 0.25); row 0 is +Y."""
    uv = env.latlong_uv(np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]))
    assert np.allclose(uv[0], (0.5, 0.5)) and np.allclose(uv[1], (0.25, 0.5))
    assert np.isclose(uv[2][1], 0.0)
    d = env.latlong_directions(8, 16)
    assert np.allclose(env.latlong_uv(d)[..., 0], (np.arange(16) + 0.5) / 16)


# ------------------------------------------------------------------ the loader
def test_loader_reads_the_dome_frame_and_refuses_what_it_cannot_draw(tmp_path):
    good = write_exr(tmp_path / "sky.exr", np.ones((8, 16, 3)))
    square = write_exr(tmp_path / "square.exr", np.ones((8, 8, 3)))
    stage = _stage(good, rotate_y=90.0)
    light = StageScene(stage).frame().lights[0]
    assert light.texture_file == good
    # rotateY(90) takes the dome's +Z to world +X.
    assert np.allclose(-np.asarray(light.direction), (1.0, 0.0, 0.0), atol=1e-6)
    for texture, fmt, words in ((square, "automatic", "not a latitude-longitude image"),
                                (good, "mirroredBall", "'mirroredBall' is not drawn"),
                                (str(tmp_path / "none.exr"), "latlong", "not found")):
        stage = _stage(texture)
        stage.GetPrimAtPath("/World/sky").GetAttribute("inputs:texture:format").Set(fmt)
        scene = StageScene(stage).frame()
        assert scene.lights[0].texture_file is None
        assert any(words in w and "/World/sky" in w for w in scene.warnings), scene.warnings


def test_dome_light_1_pole_axis_z_turns_the_pole_onto_z():
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.Sphere.Define(stage, "/ball")
    prim = stage.DefinePrim("/sky", "DomeLight_1")
    light = StageScene(stage).frame().lights[0]
    assert light.kind == "dome"
    assert np.allclose(light.axis_v, (0.0, 0.0, 1.0), atol=1e-6)  # pole "scene" = stage Z
    prim.CreateAttribute("poleAxis", Sdf.ValueTypeNames.Token).Set("Y")
    assert np.allclose(StageScene(stage).frame().lights[0].axis_v, (0.0, 1.0, 0.0), atol=1e-6)


# ------------------------------------------------------------------ the renderer

@pytest.fixture(scope="module")
def renderer():
    from usdsparkle.render.renderer import Renderer
    r = Renderer(*SIZE)
    yield r
    r.release()


def _beauty(renderer, stage) -> np.ndarray:
    images = renderer.render(StageScene(stage).frame(), aovs=("beauty",))
    assert not [w for w in renderer.stats.warnings if "sky" in w], renderer.stats.warnings
    return images["beauty"][..., :3]


@pytest.mark.gl
@pytest.mark.parametrize("mtlx", [False, True], ids=["UsdPreviewSurface", "MaterialX"])
def test_a_constant_texture_matches_the_untextured_dome(renderer, tmp_path, mtlx):
    flat = write_exr(tmp_path / "flat.exr", np.ones((16, 32, 3)))
    plain = _beauty(renderer, _stage(None, mtlx=mtlx))
    textured = _beauty(renderer, _stage(flat, mtlx=mtlx))
    assert plain.max() > 0.05
    assert relative_l1(textured, plain) <= 1e-4


@pytest.mark.gl
@pytest.mark.parametrize("mtlx", [False, True], ids=["UsdPreviewSurface", "MaterialX"])
def test_a_bright_spot_lights_the_side_facing_it_and_turns_with_the_dome(renderer, tmp_path,
                                                                         mtlx):
    spot = write_exr(tmp_path / "spot.exr", spot_image((1.0, 0.0, 0.0)))  # dome +X
    half = SIZE[0] // 2
    lit = _beauty(renderer, _stage(spot, mtlx=mtlx)).sum(-1)
    assert lit[:, half:].sum() > 20.0 * lit[:, :half].sum()   # the +X side is on the right
    turned = _beauty(renderer, _stage(spot, rotate_y=180.0, mtlx=mtlx)).sum(-1)
    assert turned[:, :half].sum() > 20.0 * turned[:, half:].sum()
    assert np.allclose(turned, lit[:, ::-1], rtol=0.05, atol=1e-3 * lit.max())


@pytest.mark.gl
def test_diffuse_sphere_shows_the_analytic_irradiance(renderer, tmp_path):
    """A Lambert sphere under L = 1 + d.y: beauty = albedo (1 + 2/3 N.y) Le. standard_surface
    with specular 0 is Lambert (the UsdPreviewSurface path always keeps a Fresnel F90 lobe);
    the preview path reads the same irradiance map and is checked for its orientation."""
    d = env.latlong_directions(64, 128)
    sky = write_exr(tmp_path / "grad.exr", np.repeat(1.0 + d[..., 1:2], 3, -1))
    stage = _stage(sky, mtlx="standard_surface")
    images = renderer.render(StageScene(stage).frame(), aovs=("beauty", "normal"))
    assert "MaterialXGenGlsl program" in renderer.stats.shading["/M"]
    beauty, normal = images["beauty"], images["normal"]
    inside = beauty[..., 3] > 0.999
    albedo = np.array([0.6, 0.3, 0.2]) * 0.5
    n_y = normal[..., 1] / np.maximum(np.linalg.norm(normal, axis=-1), 1e-9)
    expected = albedo * (1.0 + (2.0 / 3.0) * n_y)[..., None]
    assert inside.sum() > 500
    assert relative_l1(beauty[inside][:, :3], expected[inside]) <= 1e-2
    preview = renderer.render(StageScene(_stage(sky, diffuse_only=True)).frame(),
                              aovs=("beauty",))["beauty"][..., 0]
    assert preview[inside & (n_y > 0.7)].mean() > 2.0 * preview[inside & (n_y < -0.7)].mean()


@pytest.mark.gl
def test_materialx_matches_the_preview_path_under_a_textured_dome(renderer, tmp_path):
    d = env.latlong_directions(32, 64)
    image = spot_image((0.6, 0.5, 0.62), radiance=60.0) + np.repeat(0.3 + 0.2 * d[..., 1:2], 3,
                                                                     -1)
    sky = write_exr(tmp_path / "sky.exr", image)
    preview = _beauty(renderer, _stage(sky))
    mtlx = _beauty(renderer, _stage(sky, mtlx=True))
    assert "MaterialXGenGlsl program" in renderer.stats.shading["/M"]
    # The split-sum fit against MaterialX's environment terms (its directional albedo table,
    # its diffuse): 0.041 under an untextured dome (tests/test_mtlx_render.py, bound 5e-2),
    # 0.054 here, where the spot's highlight weighs more. A misplaced map (a flipped or turned
    # dome) costs far more: the spot test above puts 20x more light on the side facing it.
    assert relative_l1(mtlx, preview) <= 6e-2


@pytest.mark.gl
def test_uber_program_draws_the_textured_dome_like_the_specialised_one(tmp_path):
    from usdsparkle.render.renderer import Renderer
    spot = write_exr(tmp_path / "spot.exr", spot_image((1.0, 0.3, 0.4)))
    scene = StageScene(_stage(spot)).frame()
    special = Renderer(*SIZE, materialx=False)
    uber = Renderer(*SIZE, uber=True)
    try:
        a = special.render(scene)["beauty"]
        b = uber.render(scene)["beauty"]
    finally:
        special.release()
        uber.release()
    assert a.max() > 0.05 and relative_l1(b, a) <= 1e-4


@pytest.mark.gl
def test_unreadable_texture_warns_and_draws_the_uniform_dome(renderer, tmp_path):
    broken = tmp_path / "broken.exr"
    broken.write_bytes(b"\x76\x2f\x31\x01" + b"\0" * 20)  # the EXR magic, then nothing
    frame = StageScene(_stage(str(broken))).frame()
    plain = _beauty(renderer, _stage(None))
    if frame.lights[0].texture_file is None:  # refused by the loader (header unreadable)
        assert any("broken.exr" in w for w in frame.warnings), frame.warnings
    else:
        renderer.render(frame)
        assert any("broken.exr" in w and "uniform dome used" in w
                   for w in renderer.stats.warnings)
    image = renderer.render(frame)["beauty"][..., :3]
    assert relative_l1(image, plain) <= 1e-6


@pytest.mark.gl
def test_sparkle_under_a_textured_dome_matches_the_reference(renderer, tmp_path):
    """The sparkle's dome term (one light from the mirror direction, E = pi Le(R)) in GL and
    in the float64 reference, at the same samples; a reference that ignores the texture is
    far off (the check can fail)."""
    import dataclasses

    from usdsparkle.core.metrics import onoff_disagreement
    from usdsparkle.gl_reference import reference_sparkle
    from usdsparkle.render.visibility import render_visibility
    d = env.latlong_directions(32, 64)
    image = spot_image((0.5, 0.4, 0.77), radiance=30.0) + np.repeat(
        0.5 + 0.5 * d[..., 0:1], 3, -1)
    sky = write_exr(tmp_path / "sky.exr", image)
    scene = StageScene(_stage(sky, sparkle=True, intensity=2.0)).frame()
    gl = renderer.render(scene, aovs=("sparkle",))["sparkle"]
    vis = render_visibility(scene, *SIZE, 1)
    ref = reference_sparkle(scene, *SIZE, 1, visibility=vis)
    assert ref.max() > 0.1
    assert relative_l1(gl, ref) <= 1e-2 and onoff_disagreement(gl, ref) <= 5e-3
    plain = dataclasses.replace(scene, lights=[dataclasses.replace(scene.lights[0],
                                                                   texture_file=None)])
    wrong = reference_sparkle(plain, *SIZE, 1, visibility=vis)
    assert relative_l1(wrong, ref) > 10 * 1e-2


def test_a_texture_too_bright_for_float32_is_refused_not_inf(tmp_path):
    """Stiff case: texels of 1e30 under intensity 1e12 would be Inf in every lit pixel."""
    sky = write_exr(tmp_path / "hot.exr", np.full((8, 16, 3), 1e30))
    scene = StageScene(_stage(sky, intensity=1e12)).frame()
    assert scene.lights[0].texture_file is None
    assert any("beyond what 32-bit floats hold" in w and "/World/sky" in w
               for w in scene.warnings), scene.warnings
    ok = StageScene(_stage(sky, intensity=1e-30)).frame()  # 1e30 x 1e-30: fine
    assert ok.lights[0].texture_file == sky


@pytest.mark.gl
def test_extreme_but_finite_textures_render_finite(renderer, tmp_path):
    """A one-texel sun of 1e20 on a black sky (a stiff HDR, far below the refusal):
    the image stays finite (no NaN/Inf, ever)."""
    big = np.zeros((16, 32, 3))
    big[3, 7] = 1e20
    sky = write_exr(tmp_path / "sun.exr", big)
    image = renderer.render(StageScene(_stage(sky, intensity=1.0, sparkle=True)).frame(),
                            aovs=("beauty", "sparkle"))
    assert all(np.isfinite(a).all() for a in image.values())
