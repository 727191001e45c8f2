"""Rendered images: sparkle presence, AOVs, light kinds and linearity, camera-relative
precision, textures, ssaa, transparency, instancing, noise texture, visibility buffer and
stiff inputs. Small resolutions (the CI machine renders on the CPU)."""
from __future__ import annotations

import numpy as np
import OpenImageIO as oiio
import pytest

from imagecompare import assert_images_close, compare_images
from usdsparkle.core.params import SparkleParams
from usdsparkle.render import Renderer, render_visibility
from usdsparkle.core.perlin import perlin3
from usdsparkle.render.noise_texture import PERIOD, RESOLUTION, noise_texture_data
from testscenes import (cube, quad, scene_with, sparkle_material, sparkle_quad_scene,
                        translate, uv_sphere)
from usdsparkle.scene.types import LightData, MaterialData, TextureRef

pytestmark = pytest.mark.gl
SIZE = 64


def sphere_light(pos=(0.3, 0.4, 1.5), power=30.0):
    return LightData("/Sphere", "sphere", (power,) * 3, position=pos, radius=0.05)


def all_kinds() -> list[LightData]:
    return [
        sphere_light(),
        LightData("/Point", "point", (40.0,) * 3, position=(-0.4, 0.2, 1.2), radius=0.02),
        LightData("/Sun", "distant", (5.0e4,) * 3, direction=(-0.2, -0.3, -1.0), angle=0.53),
        LightData("/Rect", "rect", (20.0,) * 3, position=(0.0, -0.5, 1.0), width=0.3,
                  height=0.2, direction=(0.0, 0.45, -0.9)),
        LightData("/Disk", "disk", (20.0,) * 3, position=(0.5, 0.0, 1.0), radius=0.15,
                  direction=(-0.45, 0.0, -0.9)),
        LightData("/Dome", "dome", (0.2,) * 3),
    ]


def finite(images: dict) -> bool:
    return all(np.isfinite(v).all() for v in images.values())


def test_sparkle_quad_is_finite_and_sparkles():
    images = Renderer(SIZE, SIZE).render(sparkle_quad_scene(), aovs=("beauty", "sparkle",
                                                                     "normal", "depth"))
    assert finite(images)
    assert images["beauty"].shape == (SIZE, SIZE, 4)
    assert images["sparkle"].shape == (SIZE, SIZE, 3) and images["depth"].shape == (SIZE, SIZE, 1)
    lit = images["sparkle"].max(axis=-1) > 1e-3
    assert 0.01 < lit.mean() < 0.9  # flakes, not a uniform sheen
    # Flakes are brighter than the base shading around them.
    assert images["sparkle"].max() > 5 * np.median(images["beauty"][..., :3])
    # The quad fills the middle: depth there is about the camera distance 1.5 m.
    assert 1.49 < images["depth"][SIZE // 2, SIZE // 2, 0] < 1.52
    np.testing.assert_allclose(images["normal"][SIZE // 2, SIZE // 2], (0, 0, 1), atol=1e-5)


def test_no_sparkle_without_the_api_or_with_method_none():
    plain = Renderer(SIZE, SIZE).render(sparkle_quad_scene(None), aovs=("beauty", "sparkle"))
    assert np.count_nonzero(plain["sparkle"]) == 0 and plain["beauty"][..., :3].max() > 0
    off = Renderer(SIZE, SIZE, method_override="none").render(sparkle_quad_scene(),
                                                               aovs=("sparkle",))
    assert np.count_nonzero(off["sparkle"]) == 0


def test_wang2016_is_sparser_than_multigrid():
    scene = sparkle_quad_scene()
    multi = Renderer(SIZE, SIZE).render(scene, aovs=("sparkle",))["sparkle"]
    wang = Renderer(SIZE, SIZE, method_override="wang2016").render(scene, aovs=("sparkle",))
    assert 0 < np.count_nonzero(wang["sparkle"].max(-1)) < np.count_nonzero(multi.max(-1))


def test_three_lights_equal_the_sum_of_single_light_renders():
    lights = [sphere_light((0.3, 0.4, 1.5)), sphere_light((-0.5, 0.1, 1.0), 10.0),
              LightData("/Sun", "distant", (2.0,) * 3, direction=(0.1, -0.2, -1.0))]
    renderer = Renderer(SIZE, SIZE, sparkle_skip_below=0.0)
    params = SparkleParams(roughness_x=0.3, roughness_y=0.6)
    together = renderer.render(sparkle_quad_scene(params, lights=[*lights]),
                               aovs=("beauty", "sparkle"))
    assert renderer.stats.lights_after_culling == 3
    parts = [renderer.render(sparkle_quad_scene(params, lights=[light]),
                             aovs=("beauty", "sparkle")) for light in lights]
    for aov in ("beauty", "sparkle"):
        total = sum(p[aov][..., :3] for p in parts)
        assert together[aov][..., :3].max() > 0
        np.testing.assert_allclose(together[aov][..., :3], total, rtol=2e-4, atol=1e-6)


def test_each_light_kind_gives_finite_positive_light():
    for light in all_kinds():
        for params in (None, SparkleParams()):
            images = Renderer(32, 32).render(sparkle_quad_scene(params, lights=[light]),
                                             aovs=("beauty", "sparkle"))
            assert finite(images), light.kind
            rgb = images["beauty"][..., :3]
            assert rgb.min() >= 0 and rgb.mean() > 1e-4, (light.kind, rgb.mean())
    images = Renderer(32, 32).render(sparkle_quad_scene(lights=all_kinds()), aovs=("sparkle",))
    assert images["sparkle"].max() > 0


def test_default_light_when_the_scene_has_none():
    images = Renderer(32, 32).render(sparkle_quad_scene(None, lights=[]))
    assert images["beauty"][16, 16, :3].mean() > 1e-3


def test_light_range_culls_per_object():
    far_light = LightData("/Far", "sphere", (1.0,) * 3, position=(50.0, 0, 0), radius=0.1,
                          range=5.0)
    renderer = Renderer(16, 16)
    renderer.render(sparkle_quad_scene(lights=[sphere_light(), far_light]))
    assert renderer.stats.lights_per_draw == [1]


@pytest.mark.parametrize("space", ["object"])
def test_far_from_origin_renders_like_at_the_origin(space):
    params = SparkleParams(space=space)
    at_origin = Renderer(SIZE, SIZE).render(sparkle_quad_scene(params), aovs=("beauty",))
    far = Renderer(SIZE, SIZE).render(sparkle_quad_scene(params, offset=(1e5, -3e4, 2e5)),
                                      aovs=("beauty",))
    assert at_origin["beauty"][..., :3].max() > 0
    assert_images_close(far["beauty"], at_origin["beauty"], f"far_from_origin_{space}",
                        threshold=1e-3, max_fraction=0.005)


def test_world_space_far_from_origin_keeps_fine_flakes():
    """World-space grid 1e5 m out: float32 alone would quantise fract(p) to a few levels
    (p ~ 3e6 cells); the float64 rebasing keeps flakes as many and as round as at the origin."""
    params = SparkleParams(space="world")
    near = Renderer(SIZE, SIZE).render(sparkle_quad_scene(params), aovs=("sparkle",))["sparkle"]
    far = Renderer(SIZE, SIZE).render(sparkle_quad_scene(params, offset=(1e5, 0, 0)),
                                      aovs=("sparkle",))["sparkle"]
    assert np.isfinite(far).all()
    lit_near, lit_far = (near.max(-1) > 1e-3).mean(), (far.max(-1) > 1e-3).mean()
    assert lit_far == pytest.approx(lit_near, rel=0.35)
    # Distinct flake intensities: a quantised grid would give only a handful.
    assert len(np.unique(np.round(far[far.max(-1) > 1e-3, 0], 5))) > 50


def _write_png(path, pixels: np.ndarray) -> None:
    h, w, c = pixels.shape
    buf = oiio.ImageBuf(oiio.ImageSpec(w, h, c, oiio.UINT8))
    buf.set_pixels(oiio.ROI(0, w, 0, h, 0, 1, 0, c), pixels.astype(np.uint8))
    assert buf.write(str(path)), buf.geterror()


def test_diffuse_texture_shows_up(tmp_path):
    # Left half red, right half green (8-bit: decoded as sRGB).
    img = np.zeros((4, 4, 3), np.uint8)
    img[:, :2, 0] = 255
    img[:, 2:, 1] = 255
    _write_png(tmp_path / "tex.png", img)
    ref = TextureRef(str(tmp_path / "tex.png"), wrap_s="clamp", wrap_t="clamp")
    mat = MaterialData("/Mat", inputs={"diffuseColor": (0.0, 0.0, 1.0), "roughness": 0.9},
                       textures={"diffuseColor": ref})
    scene = scene_with([quad()], [mat], [LightData("/D", "distant", (1.0,) * 3)], eye=(0, 0, 1.2))
    renderer = Renderer(32, 32)
    rgb = renderer.render(scene)["beauty"][..., :3]
    assert renderer.stats.variant_keys[0].textures == ("diffuseColor",)
    left, right = rgb[16, 8], rgb[16, 24]
    assert left[0] > 5 * left[1] and right[1] > 5 * right[0]
    assert left[2] < 0.05 * left[0]  # the constant blue is replaced by the texture
    # An unreadable file falls back to the texture's fallback value, with a warning.
    missing = MaterialData("/Mat", inputs={"diffuseColor": (0.0, 0.0, 1.0), "roughness": 0.9}, textures={
        "diffuseColor": TextureRef(str(tmp_path / "missing.png"), fallback=(1.0, 1.0, 0.0, 1.0))})
    scene2 = scene_with([quad()], [missing], [LightData("/D", "distant", (1.0,) * 3)],
                        eye=(0, 0, 1.2))
    r2 = Renderer(32, 32)
    c = r2.render(scene2)["beauty"][16, 16, :3]
    assert c[0] > 0 and c[1] > 0 and c[2] < 0.1 * c[0]  # yellow fallback, blue only specular
    assert any("missing.png" in w for w in r2.stats.warnings)


def test_normal_map_changes_the_shading(tmp_path):
    tilted = np.zeros((2, 2, 3), np.uint8)
    tilted[...] = (200, 128, 200)  # a normal tilted towards +X in tangent space
    _write_png(tmp_path / "n.png", tilted)
    ref = TextureRef(str(tmp_path / "n.png"), color_space="raw", scale=(2, 2, 2, 1),
                     bias=(-1, -1, -1, 0))
    flat = MaterialData("/Mat", inputs={"roughness": 0.9})
    bumped = MaterialData("/Mat", inputs={"roughness": 0.9}, textures={"normal": ref})
    light = [LightData("/D", "distant", (1.0,) * 3, direction=(-1.0, 0.0, -1.0))]
    a = Renderer(16, 16).render(scene_with([quad()], [flat], light, eye=(0, 0, 1.2)),
                                aovs=("normal",))["normal"]
    b = Renderer(16, 16).render(scene_with([quad()], [bumped], light, eye=(0, 0, 1.2)),
                                aovs=("normal",))["normal"]
    assert a[8, 8, 0] == pytest.approx(0.0, abs=1e-5) and b[8, 8, 0] > 0.4


def test_ssaa_output_size_and_box_filter():
    scene = sparkle_quad_scene(None)
    one = Renderer(24, 16).render(scene)["beauty"]
    two = Renderer(24, 16, ssaa=2).render(scene)["beauty"]
    assert one.shape == two.shape == (16, 24, 4)
    # Inside the quad the base shading is smooth: ssaa changes it only slightly.
    np.testing.assert_allclose(two[6:10, 10:14], one[6:10, 10:14], rtol=0.05)


def test_transparency_and_cutout():
    half = Renderer(16, 16).render(sparkle_quad_scene(None, opacity=0.5))["beauty"]
    assert half[8, 8, 3] == pytest.approx(0.5, abs=1e-6)
    gone = Renderer(16, 16).render(sparkle_quad_scene(None, opacity=0.2, opacityThreshold=0.5))
    assert gone["beauty"][8, 8, 3] == 0.0


def test_instances_draw_every_instance():
    mesh = cube(0.3)
    mesh.instance_transforms = np.stack([translate((-0.4, 0, 0)), translate((0.4, 0, 0))])
    scene = scene_with([mesh], [sparkle_material()], [sphere_light()], eye=(0, 0, 2.0))
    renderer = Renderer(48, 24)
    alpha = renderer.render(scene)["beauty"][..., 3]
    assert renderer.stats.triangles == 24 and renderer.stats.draw_calls == 1
    # Instances at x = -0.4 and +0.4 m land near columns 17 and 31 (2.88 m across 48 px).
    assert alpha[12, 17] == 1.0 and alpha[12, 31] == 1.0 and alpha[12, 24] == 0.0


def test_noise_texture_mapping_and_render():
    data = noise_texture_data()
    assert data.shape == (RESOLUTION,) * 3 and data.dtype == np.float16
    # Texel (i, j, k) = periodic Perlin at the texel centre (i + 0.5) * PERIOD / RESOLUTION.
    i, j, k = 5, 77, 120
    c = lambda n: (n + 0.5) * PERIOD / RESOLUTION  # noqa: E731
    expected = perlin3(np.array([c(i), c(j), c(k)]), period=PERIOD)
    assert float(data[k, j, i]) == pytest.approx(float(expected), abs=1e-3)
    assert np.abs(data).max() > 0.3
    renderer = Renderer(SIZE, SIZE, noise="texture")
    images = renderer.render(sparkle_quad_scene(), aovs=("sparkle",))
    assert renderer.stats.variant_keys[0].noise == "texture"
    assert finite(images) and (images["sparkle"].max(-1) > 1e-3).mean() > 0.01


def _run_fragment(tmp_path, body: str, size: int = 16) -> np.ndarray:
    """Evaluate a fragment shader that includes shaders/ files over a size x size grid."""
    import shutil

    import moderngl

    from usdsparkle.render.context import gl_context
    from usdsparkle.render.variants import compile_program
    from usdsparkle.resources import shaders_dir

    for name in ("perlin.glsl", "pcg.glsl"):
        shutil.copy(shaders_dir() / name, tmp_path / name)
    (tmp_path / "v.glsl").write_text(
        "void main() { vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2);"
        " gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0); }\n")
    (tmp_path / "f.glsl").write_text(body)
    ctx = gl_context()
    program = compile_program(ctx, "v.glsl", "f.glsl", {}, search_dir=tmp_path).program
    target = ctx.texture((size, size), 4, dtype="f4")
    fbo = ctx.framebuffer(color_attachments=[target])
    vao = ctx.vertex_array(program, [])
    try:
        fbo.use()
        fbo.viewport = (0, 0, size, size)
        fbo.clear()
        vao.render(moderngl.TRIANGLES, vertices=3)
        return np.frombuffer(target.read(), np.float32).reshape(size, size, 4).astype(np.float64)
    finally:
        for obj in (vao, fbo, target, program):
            obj.release()


def test_glsl_perlin_matches_numpy_perlin(tmp_path):
    out = _run_fragment(tmp_path, '''#include "perlin.glsl"
out vec4 o;
void main() {
    vec2 p = gl_FragCoord.xy;
    vec3 q = vec3(p.x * 0.173 - 3.1, p.y * 0.219 + 100.7, p.x * 0.05 - p.y * 0.031 - 700.37);
    o = vec4(perlin3(q), q);
}
''')
    q = out[..., 1:]
    expected = perlin3(q.astype(np.float64), period=256)
    assert np.abs(expected).max() > 0.3
    np.testing.assert_allclose(out[..., 0], expected, atol=2e-5)


def test_glsl_pcg3d_matches_numpy(tmp_path):
    from usdsparkle.core.pcg import pcg3d

    out = _run_fragment(tmp_path, '''#include "pcg.glsl"
out vec4 o;
void main() {
    uvec2 p = uvec2(gl_FragCoord.xy);
    uvec3 h = pcg3d(uvec3(p.x * 977u, p.y + 65530u, 4000000000u + p.x));
    o = vec4(vec3(h & 0xFFFFu), float(h.x >> 16u));
}
''')
    y, x = np.mgrid[0:16, 0:16].astype(np.uint64)
    h = pcg3d(np.stack([x * 977, y + 65530, 4000000000 + x], -1).astype(np.uint32))
    np.testing.assert_array_equal(out[..., :3], h & 0xFFFF)
    np.testing.assert_array_equal(out[..., 3], h[..., 0] >> 16)


def test_runtime_and_texture_noise_are_different_functions():
    # quality paper: the footprint filter blends this distant quad to its noise-free mean.
    paper = SparkleParams(quality="paper")
    runtime = Renderer(32, 32).render(sparkle_quad_scene(paper), aovs=("sparkle",))["sparkle"]
    texture = Renderer(32, 32, noise="texture").render(sparkle_quad_scene(paper),
                                                       aovs=("sparkle",))["sparkle"]
    assert compare_images(runtime, texture, 1e-3).failing_fraction > 0.01


def test_early_out_changes_the_image_below_its_threshold():
    scene = sparkle_quad_scene(lights=[sphere_light(power=1e-4), sphere_light((-1, 0, 1), 3.0)])
    exact = Renderer(SIZE, SIZE, sparkle_skip_below=0.0).render(scene, aovs=("sparkle",))
    fast = Renderer(SIZE, SIZE).render(scene, aovs=("sparkle",))
    assert exact["sparkle"].max() > 0
    assert np.abs(exact["sparkle"] - fast["sparkle"]).max() <= 1e-6


def test_visibility_buffer_rebuilds_sample_positions():
    sphere = uv_sphere(0.5, rings=8, segments=12)
    scene = scene_with([sphere], [sparkle_material()], [sphere_light()], eye=(0, 0, 2.0))
    vis = render_visibility(scene, 16, 16, ssaa=2)
    assert vis["item"].shape == (32, 32) and vis["barycentrics"].shape == (32, 32, 3)
    hit = vis["item"] >= 0
    assert hit[16, 16] and not hit[0, 0]
    b = vis["barycentrics"][hit].astype(np.float64)
    np.testing.assert_allclose(b.sum(-1), 1.0, atol=1e-5)
    tris = sphere.indices[vis["triangle"][hit]]
    rebuilt = np.einsum("nk,nkc->nc", b, sphere.positions[tris])
    np.testing.assert_allclose(rebuilt, vis["position"][hit], atol=1e-5)
    # The visible points face the camera.
    assert (rebuilt[:, 2] > 0).all()


@pytest.mark.parametrize("case", ["tiny_roughness", "grazing_camera", "camera_on_surface",
                                  "huge_jitter", "every_pixel_sparkles", "normal_incidence",
                                  "degenerate_frame", "far_camera"])
def test_stiff_inputs_stay_finite(case):
    params = SparkleParams()
    inputs = {}
    eye, target = (0.0, 0.0, 1.5), (0.0, 0.0, 0.0)
    mesh = quad()
    lights = [sphere_light()]
    if case == "tiny_roughness":
        params = SparkleParams(roughness_x=1e-4, roughness_y=1e-4, specular=10.0)
        inputs = {"roughness": 1e-4, "clearcoat": 1.0, "clearcoatRoughness": 0.0}
        lights = [sphere_light((0, 0, 1.5)), LightData("/D", "distant", (5.0,) * 3)]
    elif case == "grazing_camera":
        eye, target = (0.0, -3.0, 1e-4), (0.0, 0.0, 0.0)
        lights = [LightData("/D", "distant", (5.0,) * 3, direction=(0.0, 1.0, -1e-5))]
    elif case == "camera_on_surface":
        eye, target = (0.0, 0.0, 1e-6), (0.0, 0.3, 0.0)
    elif case == "huge_jitter":
        params = SparkleParams(jitter=1e8, noise_density=1e6)
    elif case == "every_pixel_sparkles":
        params = SparkleParams(scale=400.0, size=1.0)
    elif case == "normal_incidence":
        lights = [sphere_light((0, 0, 1.5)), LightData("/Dome", "dome", (1.0,) * 3)]
    elif case == "degenerate_frame":
        params = SparkleParams(roughness_x=0.2, roughness_y=0.7)
        mesh.tangents[:] = (0.0, 0.0, 1.0)  # parallel to the normal
        mesh.normals[0] = 0.0  # one zero-length normal
    elif case == "far_camera":
        eye = (0.0, 0.0, 1e6)
    scene = scene_with([mesh], [sparkle_material(sparkle=params, **inputs)], lights, eye=eye,
                       target=target)
    images = Renderer(32, 32).render(scene, aovs=("beauty", "sparkle", "normal", "depth"))
    assert finite(images), case
    if case == "every_pixel_sparkles":
        assert (images["sparkle"].max(-1) > 0).mean() > 0.5
