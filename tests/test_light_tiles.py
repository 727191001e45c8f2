"""Per-pixel tile light lists with merged far lights (render/light_clusters.py): the cells
bound what their tiles show, each pixel loops over its own tile's list in one pass per draw,
uncut lists are the flat loop's lights in order (the same image), merged representatives
keep the lights' power, shiny surfaces merge less than rough ones, and bad ratios are
refused."""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from usdsparkle.render.camera import clip_range, projection, view_rotation
from usdsparkle.render.light_clusters import (LIGHT_MERGE, MERGE_FULL_ALPHA,
                                              MERGE_MAX_RADIUS, Tile, build_tree,
                                              camera_frame, cut_pairs, frame_tile_lists,
                                              frame_tiles, lobe_merge_scale, narrowest_lobe)
from usdsparkle.render.lights import LIGHT_CUTOFF_MAX_ERROR
from usdsparkle.render.renderer import Renderer
from usdsparkle.scene.light_reach import (NODE_ROWS, TILED_MAX_LIGHTS, TILED_MIN_LIGHTS,
                                         aabb_distance, reaches_at)
from testscenes import cube, quad, scene_with, sparkle_material, translate
from usdsparkle.scene.types import CameraData, LightData, look_at
from usdsparkle.stability import relative_l1


def draw_tiles(camera, proj, view, samples, lo, hi, columns=None):
    """The tiles a draw with world box [lo, hi] covers, each with its cell (frame_tiles)."""
    return frame_tiles(camera, proj, view, samples, [(lo, hi)], columns)[0]


def cut(tree, lo, hi, frame, origin, merge) -> list[np.ndarray]:
    """Per cell, the node ids of its cut, ascending (light_clusters.cut_pairs)."""
    cc, cn = cut_pairs(tree, lo, hi, frame, origin, merge)
    bounds = np.searchsorted(cc, np.arange(len(lo) + 1))
    return [cn[bounds[k]:bounds[k + 1]] for k in range(len(lo))]


def _field(n: int, seed: int = 3, height: float = 0.4, spread: float = 6.0) -> list[LightData]:
    """`n` sphere lights of varied power over a square `spread` m wide, `height` m above z=0."""
    rng = np.random.default_rng(seed)
    xy = (rng.random((n, 2)) - 0.5) * spread
    le = 5.0 + 20.0 * rng.random(n)
    return [LightData(f"/L{k}", "sphere", (le[k], 0.8 * le[k], 0.6 * le[k]),
                      position=(xy[k, 0], xy[k, 1], height * (0.5 + rng.random())), radius=0.02)
            for k in range(n)]


def _floor_scene(lights, **kw):
    """A 12 m quad (two triangles: drawn per tile) seen from above at an angle."""
    return scene_with([quad(12.0)], [sparkle_material(sparkle=None, roughness=0.5)], lights,
                      eye=(0.0, -7.0, 5.0), target=(0.0, 0.0, 0.0), **kw)


def test_every_visible_point_of_a_draw_lies_in_its_tiles_cell():
    scene = _floor_scene(_field(4))
    camera = scene.camera
    lo, hi = np.array([-6.0, -6.0, 0.0]), np.array([6.0, 6.0, 0.5])
    near, far = clip_range(camera, lo, hi)
    w, h = 160, 90
    proj, view = projection(camera, w, h, near, far), view_rotation(camera)
    tiles = draw_tiles(camera, proj, view, (w, h), lo, hi, columns=8)
    assert 8 < len(tiles) <= 8 * 5
    rng = np.random.default_rng(0)
    pts = lo + (hi - lo) * rng.random((20000, 3))
    rel = pts - camera.position
    cam = rel @ view.T
    clip = np.c_[cam, np.ones(len(cam))] @ proj.T
    ndc = clip[:, :3] / clip[:, 3:4]
    seen = (clip[:, 3] > 0) & np.all(np.abs(ndc) < 1.0, axis=1)
    assert seen.sum() > 5000
    px = (ndc[seen, :2] + 1.0) * 0.5 * np.array([w, h])
    local = rel[seen] @ camera_frame(camera)
    by_rect = {(t.rect[0], t.rect[1]): t for t in tiles}
    size = tiles[0].rect[2]
    for p, q in zip(px, local):
        tile = by_rect[(int(p[0] // size) * size, int(p[1] // size) * size)]
        assert np.all(q >= tile.lo - 1e-6) and np.all(q <= tile.hi + 1e-6), (p, q)
    # each cell is much smaller than the box: the clipping works
    assert max(float(np.prod(t.hi - t.lo)) for t in tiles) < 0.25 * float(np.prod(hi - lo + [0, 0, 1]))


def test_one_tile_cell_is_the_box_in_view_and_a_box_out_of_view_has_none():
    scene = _floor_scene(_field(4))
    camera = scene.camera
    w, h = 160, 90
    lo, hi = np.array([-0.5, -0.5, 0.0]), np.array([0.5, 0.5, 1.0])
    near, far = clip_range(camera, lo - 10, hi + 10)
    proj, view = projection(camera, w, h, near, far), view_rotation(camera)
    (tile,) = draw_tiles(camera, proj, view, (w, h), lo, hi, columns=1)
    assert tile.rect == (0, 0, w, h)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])]) - camera.position
    local = corners @ camera_frame(camera)
    np.testing.assert_allclose(tile.lo, local.min(0), atol=1e-9)
    np.testing.assert_allclose(tile.hi, local.max(0), atol=1e-9)
    behind = np.array(camera.position) + np.array([0.0, -3.0, 0.0])  # the camera looks at +y
    assert draw_tiles(camera, proj, view, (w, h), behind - 0.1, behind + 0.1, columns=1) == []
    aside = np.array([40.0, 0.0, 0.0])  # in front, far off to the side
    assert draw_tiles(camera, proj, view, (w, h), aside - 0.1, aside + 0.1, columns=1) == []


def _slow_tiles(camera, proj, view, samples, lo, hi, columns):
    """{(column, row): (cell lo, cell hi)} by the definition, tile by tile: every triple of
    the tile's planes (the box's six faces, the near plane unless orthographic, the tile's
    four sides) solved alone (np.linalg.solve), its point kept where it satisfies them all;
    a tile with no such point is missed."""
    width, height = samples
    size = -(-width // columns)
    ortho = camera.projection == "orthographic"
    m = np.linalg.inv(view)
    rel_lo, rel_hi = lo - camera.position, hi - camera.position
    box = [np.r_[s * m[a], -s * b[a]] for a in range(3)
           for s, b in ((1.0, rel_lo), (-1.0, rel_hi))]
    if not ortho:
        box.append(np.array([0.0, 0.0, -1.0, -proj[2, 3] / (proj[2, 2] - 1.0)]))
    to_frame = m.T @ camera_frame(camera)
    found = {}
    for row in range(-(-height // size)):
        for col in range(-(-width // size)):
            x0, x1 = 2 * col * size / width - 1, 2 * min((col + 1) * size, width) / width - 1
            y0, y1 = 2 * row * size / height - 1, 2 * min((row + 1) * size, height) / height - 1
            planes = np.array(box + [proj[0] - x0 * proj[3], x1 * proj[3] - proj[0],
                                     proj[1] - y0 * proj[3], y1 * proj[3] - proj[1]])
            points = []
            for triple in itertools.combinations(range(len(planes)), 3):
                a = planes[list(triple)]
                if abs(np.linalg.det(a[:, :3])) < 1e-9:
                    continue
                p = np.linalg.solve(a[:, :3], -a[:, 3])
                if np.all(planes[:, :3] @ p + planes[:, 3] >= -1e-7 * (1 + np.abs(p).max())):
                    points.append(p @ to_frame)
            if points:
                found[(col, row)] = (np.min(points, 0), np.max(points, 0))
    return found


@pytest.mark.parametrize("case", ["crosses the near plane", "orthographic", "inside one tile"])
def test_cells_are_the_box_clipped_by_each_tiles_frustum(case):
    """frame_tiles against the definition (_slow_tiles): the same tiles, the same cells, where
    the box crosses the near plane (every tile is a candidate), under an orthographic
    camera (no near plane, parallel tile planes) and for a box inside one tile of many; a
    box given with others gets the tiles it gets alone."""
    eye, target = np.array([0.0, -7.0, 5.0]), np.zeros(3)
    camera = CameraData(None, look_at(eye, target),
                        "orthographic" if case == "orthographic" else "perspective",
                        horizontal_aperture=9.0 if case == "orthographic" else 0.036,
                        vertical_aperture=6.0 if case == "orthographic" else 0.024, near=0.5)
    lo, hi = {"crosses the near plane": (eye - [1.5, 0.3, 1.0], eye + [1.0, 4.0, 0.6]),
              "orthographic": (np.array([-3.0, -1.0, -0.5]), np.array([2.0, 1.5, 0.7])),
              "inside one tile": (np.array([0.31, 0.2, 0.1]), np.array([0.36, 0.26, 0.14]))}[case]
    w, h, columns = 160, 90, 8
    near, far = clip_range(camera, lo - 10, hi + 10)
    proj, view = projection(camera, w, h, near, far), view_rotation(camera)
    expected = _slow_tiles(camera, proj, view, (w, h), lo, hi, columns)
    assert (len(expected) == 1) if case == "inside one tile" else (len(expected) > 8)
    ground = (np.array([-6.0, -6.0, -0.1]), np.array([6.0, 6.0, 0.0]))
    tiles, with_ground = frame_tiles(camera, proj, view, (w, h), [(lo, hi), ground], columns)
    alone = frame_tiles(camera, proj, view, (w, h), [(lo, hi)], columns)[0]
    assert [(t.rect, t.column, t.row, *t.lo, *t.hi) for t in tiles] == \
        [(t.rect, t.column, t.row, *t.lo, *t.hi) for t in alone]
    assert {(t.column, t.row) for t in tiles} == set(expected)
    size = -(-w // columns)
    for t in tiles:
        assert t.rect == (t.column * size, t.row * size, min(size, w - t.column * size),
                          min(size, h - t.row * size))
        np.testing.assert_allclose(t.lo, expected[(t.column, t.row)][0], atol=1e-9)
        np.testing.assert_allclose(t.hi, expected[(t.column, t.row)][1], atol=1e-9)
    assert with_ground  # the other box has its own tiles


def test_narrow_lobes_scale_the_merge_ratio_down():
    values = {"roughness": 0.8, "clearcoat": 0.0, "clearcoatRoughness": 0.01}
    assert lobe_merge_scale(narrowest_lobe(values, set(), None, False)) == 1.0  # alpha 0.64
    shiny = dict(values, roughness=0.3)
    assert lobe_merge_scale(narrowest_lobe(shiny, set(), None, False)) == pytest.approx(
        (0.09 / MERGE_FULL_ALPHA) ** 2)
    # the clearcoat's lobe counts where the coat is on; the sparkle's Ward lobe counts
    assert narrowest_lobe(dict(values, clearcoat=0.5, clearcoatRoughness=0.1), set(), None,
                          False) == pytest.approx(0.01)
    assert narrowest_lobe(values, set(), 0.2, False) == pytest.approx(0.2)
    # a textured roughness may be anywhere: the narrowest lobe; glints: nothing merges
    assert lobe_merge_scale(narrowest_lobe(values, {"roughness"}, None, False)) < 1e-6
    assert lobe_merge_scale(narrowest_lobe(values, set(), None, True)) == 0.0


def test_a_shiny_floor_keeps_longer_lists_than_a_rough_one():
    lights = _field(60, spread=12.0)
    lists = {}
    for roughness in (0.8, 0.3):
        scene = scene_with([quad(12.0)], [sparkle_material(sparkle=None, roughness=roughness)],
                           [LightData(**vars(x)) for x in lights], eye=(0.0, -7.0, 5.0))
        r = Renderer(160, 90, light_cutoff=0.0, light_merge=0.3)
        try:
            r.render(scene)
            assert r.stats.tile_draws > 8
            lists[roughness] = r.stats.tile_mean_lights
        finally:
            r.release()
    assert lists[0.3] > 1.5 * lists[0.8]


def test_opaque_draws_behind_others_are_not_shaded():
    """A ground listed first and a box standing on it: the box is drawn first (the nearer far
    extent), so the early depth test skips the ground's fragments behind it, and the image
    is the one of the other order."""
    box = cube(1.0, prim_path="/Box")
    box.local_to_world = translate((0.0, 0.0, 0.5))
    ground = quad(12.0, prim_path="/Ground")
    lights = [LightData("/Key", "sphere", (40.0, 40.0, 40.0), position=(1.0, -2.0, 3.0),
                        radius=0.05)]
    images, shaded = [], []
    for meshes in ([ground, box], [box, ground]):
        scene = scene_with(list(meshes), [sparkle_material(sparkle=None)], lights,
                           eye=(0.0, -4.0, 3.0))
        r = Renderer(96, 54)
        try:
            image = r.render(scene)["beauty"]
            fbo, _ = r._framebuffer(False)
            query = r.ctx.query(samples=True)
            with query:
                r._draw_frame(scene, ("beauty",), fbo)
            r.ctx.finish()
        finally:
            r.release()
        images.append(image)
        shaded.append(query.samples)
        covered = int((image[..., 3] > 0).sum())
        assert covered > 2000
        assert query.samples == covered  # each covered sample shaded once: no overdraw
    np.testing.assert_array_equal(images[0], images[1])


def test_uncut_lists_are_every_reaching_light_in_order():
    lights = _field(40)
    rng = np.random.default_rng(1)
    lo = (rng.random((30, 3)) - 0.5) * 8.0
    hi = lo + rng.random((30, 3)) * 2.0
    frame, origin = np.eye(3), np.zeros(3)
    tree = build_tree(lights, [math.inf] * len(lights), 0.0)
    for ids in cut(tree, lo, hi, frame, origin, 0.0):
        np.testing.assert_array_equal(ids, np.arange(len(lights)))
    threshold = 2e-3  # the cutoff irradiance: reaches of 1.8 to 4 m
    reaches = reaches_at(lights, threshold)
    tree = build_tree(lights, reaches, threshold)
    for k, ids in enumerate(cut(tree, lo, hi, frame, origin, 0.0)):
        expected = [j for j, x in enumerate(lights)
                    if aabb_distance(np.asarray(x.position), lo[k], hi[k]) < reaches[j]]
        assert list(ids) == expected


def test_a_nodes_reach_is_its_summed_powers_at_the_cutoff_irradiance():
    """Each node reaches where its lights' summed power (brightest channel, as packed) gives
    the cutoff irradiance the renderer's reaches came from (scene/light_reach), so a node is
    never cut where one of its lights reaches; a leaf keeps its own reach."""
    lights = _field(40)
    threshold = 2e-3
    reaches = reaches_at(lights, threshold)
    tree = build_tree(lights, reaches, threshold)
    power = tree.rows[:tree.leaves, 1, :3].astype(np.float64)

    def summed(node: int) -> np.ndarray:
        if node < tree.leaves:
            return power[node]
        return summed(tree.left[node]) + summed(tree.right[node])

    assert tree.reach[:tree.leaves].tolist() == reaches
    for node in range(tree.leaves, len(tree.reach)):
        assert tree.reach[node] == pytest.approx(
            math.sqrt(float(summed(node).max()) / threshold), rel=1e-12)
        assert tree.reach[node] >= max(tree.reach[tree.left[node]], tree.reach[tree.right[node]])
    uncut = build_tree(lights, reaches_at(lights, 0.0), 0.0)
    assert np.isinf(uncut.reach).all()


def test_each_tiles_header_points_at_its_cells_cut():
    """frame_tile_lists' layout (shaders/light_tiles.glsl reads it): per draw a header of 3
    ints per tile of its grid's rectangle, row-major (first entry, leaves, representatives),
    then the lists; a tile of the rectangle without a cell lists nothing, a draw without
    tiles gets a 1x1 grid listing nothing. Checked against each cell's cut alone."""
    lights = _field(40)
    rng = np.random.default_rng(2)
    tree = build_tree(lights, reaches_at(lights, 2e-3), 2e-3)
    places = [[(2, 1), (4, 1), (3, 2)], [], [(0, 0), (1, 0)], [(5, 2)]]
    draws = []
    for at in places:
        lo = (rng.random((len(at), 3)) - 0.5) * 8.0
        draws.append([Tile((20 * c, 20 * r, 20, 20), a, a + rng.random(3), c, r)
                      for (c, r), a in zip(at, lo)])
    merges = [0.3, 0.3, 0.0, 0.6]
    data, grids = frame_tile_lists(tree, draws, np.eye(3), np.zeros(3), merges)
    assert data.dtype == np.int32
    headers = sum(3 * g.columns * g.rows for g in grids)
    entries = 0
    for tiles, grid, merge in zip(draws, grids, merges):
        assert grid.tiles == len(tiles)
        lengths, merged = [], False
        cols, rows = [t.column for t in tiles] or [0], [t.row for t in tiles] or [0]
        assert (grid.column, grid.row) == ((min(cols), min(rows)) if tiles else (0, 0))
        assert (grid.columns, grid.rows) == (max(cols) - min(cols) + 1, max(rows) - min(rows) + 1)
        cell_at = {(t.column, t.row): t for t in tiles}
        for r in range(grid.rows):
            for c in range(grid.columns):
                first, leaves, reps = data[grid.base + 3 * (r * grid.columns + c):][:3]
                assert first >= headers
                t = cell_at.get((grid.column + c, grid.row + r))
                if t is None:
                    assert leaves == reps == 0
                    continue
                (ids,) = cut(tree, t.lo[None], t.hi[None], np.eye(3), np.zeros(3), merge)
                assert list(data[first:first + leaves + reps]) == list(ids)
                assert leaves == np.count_nonzero(ids < tree.leaves)
                lengths.append(len(ids))
                merged |= reps > 0
                entries += len(ids)
        assert grid.merged == merged
        assert grid.mean_length == pytest.approx(np.mean(lengths) if lengths else 0.0)
    assert any(g.merged for g in grids) and len(data) == headers + entries


def test_a_representative_carries_its_lights_power_centroid_and_spread():
    lights = _field(40)
    tree = build_tree(lights, [math.inf] * len(lights), 0.0)
    # the root's rows in the frame's node block (what the shaders read), camera at 0
    block = tree.node_rows(np.zeros(3))
    assert tree.root >= tree.leaves and block.shape == (len(tree.reach) * NODE_ROWS, 4)
    merged = block[NODE_ROWS * tree.root:NODE_ROWS * (tree.root + 1)]
    assert merged.shape == (NODE_ROWS, 4) == (4, 4)
    power = sum(np.asarray(x.radiance) * math.pi * x.radius ** 2 for x in lights)
    np.testing.assert_allclose(merged[1, :3], power, rtol=1e-5)
    pos = np.array([x.position for x in lights])
    w = np.array([sum(x.radiance) for x in lights])
    centre = (w[:, None] * pos).sum(0) / w.sum()
    np.testing.assert_allclose(merged[0, :3], centre, rtol=1e-5, atol=1e-6)
    cov = np.cov(pos.T, aweights=w, bias=True)
    np.testing.assert_allclose(merged[2, :3], np.diag(cov), rtol=1e-4)
    np.testing.assert_allclose(merged[3, :2], [cov[0, 2], cov[1, 2]], rtol=1e-4, atol=1e-6)
    # merged far away, a cell sees a few representatives; close by, its own lights
    far = cut(tree, np.array([[40.0, 40.0, 0.0]]), np.array([[41.0, 41.0, 0.0]]), np.eye(3),
              np.zeros(3), 0.3)[0]
    near = cut(tree, np.array([[-0.5, -0.5, 0.0]]), np.array([[0.5, 0.5, 0.0]]), np.eye(3),
               np.zeros(3), 0.3)[0]
    assert len(far) < 4 and all(i >= len(lights) for i in far)
    assert np.any(near < len(lights))


def test_a_group_merges_by_its_spread_not_its_outlier():
    """A tight cluster with one faint outlier has a large radius but a small spread (the
    power-weighted rms distance, the lights' radii counted): it merges for a cell at a
    distance where the radius test would keep it apart, and not where its radius would
    reach past MERGE_MAX_RADIUS of the distance."""
    tight = [LightData(f"/T{k}", "sphere", (10.0, 10.0, 10.0), position=(0.1 * k, 0.0, 0.0),
                       radius=0.02) for k in range(4)]
    outlier = LightData("/O", "sphere", (0.1, 0.1, 0.1), position=(2.0, 0.0, 0.0), radius=0.02)
    lights = [*tight, outlier]
    tree = build_tree(lights, [math.inf] * len(lights), 0.0)
    pos = np.array([x.position for x in lights])
    w = np.array([sum(np.asarray(x.radiance) * math.pi * x.radius ** 2) for x in lights])
    centre = (w[:, None] * pos).sum(0) / w.sum()
    rms = math.sqrt((w * (((pos - centre) ** 2).sum(1) + 0.02 ** 2)).sum() / w.sum())
    assert tree.spread[tree.root] == pytest.approx(rms, rel=1e-6)
    radius = tree.radius[tree.root]
    assert radius > 5.0 * rms  # the outlier sets the radius, not the spread
    # a cell at distance D from the root's centre: merged once spread <= 0.3 D and
    # radius <= MERGE_MAX_RADIUS D, although radius > 0.3 D
    d = max(rms / 0.3, radius / MERGE_MAX_RADIUS) * 1.01
    assert radius > 0.3 * d
    cell = np.array([[centre[0], centre[1] + d, 0.0]])
    assert list(cut(tree, cell, cell, np.eye(3), np.zeros(3), 0.3)[0]) == [tree.root]
    # nearer than radius / MERGE_MAX_RADIUS: the root does not stand for them all
    d = radius / MERGE_MAX_RADIUS * 0.9
    cell = np.array([[centre[0], centre[1] + d, 0.0]])
    assert tree.root not in cut(tree, cell, cell, np.eye(3), np.zeros(3), 0.3)[0]


def test_tiled_lists_give_the_flat_image_when_nothing_is_cut():
    scene = _floor_scene(_field(TILED_MIN_LIGHTS + 8))
    flat = Renderer(160, 90, light_cutoff=0.0, light_tiles=False)
    tiled = Renderer(160, 90, light_cutoff=0.0, light_merge=0.0)
    try:
        a, b = flat.render(scene)["beauty"], tiled.render(scene)["beauty"]
        assert flat.stats.tile_draws == 0
        assert tiled.stats.tile_draws > 8  # the quad has per-tile lists
        assert not any(k.merged_lights for k in tiled.stats.variant_keys)  # nothing merged
        assert (a[..., 3] > 0).mean() > 0.5
        np.testing.assert_array_equal(a, b)
    finally:
        flat.release()
        tiled.release()


def test_a_full_node_block_of_lights_is_tiled_and_gives_the_flat_image():
    """TILED_MAX_LIGHTS local lights (a tree of 2n - 1 nodes of NODE_ROWS rows fills the
    64 KiB block: 512 since a node has 4 rows, 410 with 5), in groups of 64 over 8 quads
    that only their own group reaches (the cutoff): every quad is tiled, and with nothing
    merged the image is the flat loop's, the last nodes of the block read as the first."""
    assert (2 * TILED_MAX_LIGHTS - 1) * NODE_ROWS * 16 <= 65536 and TILED_MAX_LIGHTS == 512
    groups = TILED_MAX_LIGHTS // 64
    rng = np.random.default_rng(5)
    quads, lights = [], []
    for g in range(groups):  # a 4 x 2 grid of 2 m quads, 4 m apart
        x, y = 4.0 * (g % 4), 4.0 * (g // 4)
        item = quad(size=2.0, prim_path=f"/Q{g}")
        item.local_to_world = translate((x, y, 0.0))
        quads.append(item)
        xy = 2.0 * (rng.random((64, 2)) - 0.5)
        lights += [LightData(f"/L{g}_{k}", "sphere", (20.0, 16.0, 12.0),
                             position=(x + xy[k, 0], y + xy[k, 1], 0.3), radius=0.01)
                   for k in range(64)]
    scene = scene_with(quads, [sparkle_material(sparkle=None, roughness=0.5)], lights,
                       eye=(6.0, -2.0, 15.0), target=(6.0, 2.0, 0.0))
    cutoff = 0.04  # E_ref from a light ~0.3 m above a centre: each reaches ~1.6 m
    flat = Renderer(192, 96, light_cutoff=cutoff, light_tiles=False)
    tiled = Renderer(192, 96, light_cutoff=cutoff, light_merge=0.0)
    try:
        a, b = flat.render(scene)["beauty"], tiled.render(scene)["beauty"]
        assert flat.stats.lights_per_draw == [64] * groups and flat.stats.tile_draws == 0
        assert tiled.stats.deferred_draws == groups  # every quad tiled (and deferred)
        assert tiled.stats.tile_draws > groups
        assert (a[..., 3] > 0).mean() > 0.05 and a[..., :3].max() > 0.0
        np.testing.assert_array_equal(a, b)
    finally:
        flat.release()
        tiled.release()


def test_merged_render_is_close_in_one_pass():
    """Merged far lights, shaded in the draw's own pass (forward) or by the deferred pass:
    close to the flat loop, one draw call, and the two paths give the same image to float
    rounding (the same sums in another order)."""
    scene = _floor_scene(_field(60, spread=12.0))
    flat = Renderer(160, 90, light_cutoff=0.0, light_tiles=False)
    forward = Renderer(160, 90, light_cutoff=0.0, light_merge=0.3, deferred_lights=False)
    deferred = Renderer(160, 90, light_cutoff=0.0, light_merge=0.3)
    try:
        a = flat.render(scene)["beauty"]
        b, c = forward.render(scene)["beauty"], deferred.render(scene)["beauty"]
        assert np.all(np.isfinite(b)) and np.all(np.isfinite(c))
        assert any(k.merged_lights for k in forward.stats.variant_keys)
        assert forward.stats.merged_lights and deferred.stats.merged_lights
        assert forward.stats.tile_mean_lights < 60  # merging shortened the lists
        assert not np.array_equal(a, b)
        assert relative_l1(b[..., :3], a[..., :3]) < 0.02
        assert len(forward.programs) == 1 and forward.stats.draw_calls == 1  # one pass
        assert forward.stats.deferred_draws == 0
        assert deferred.stats.draw_calls == 1 and deferred.stats.deferred_draws == 1
        assert [k.deferred_lights for k in deferred.stats.variant_keys] == [True]
        np.testing.assert_allclose(c, b, rtol=1e-5, atol=1e-6 * float(b.max()))
    finally:
        flat.release()
        forward.release()
        deferred.release()


def _deferred_mix_scene():
    """A floor of base shading (deferred), a sparkle cube standing on it (tiled, forward:
    it hides floor pixels from the deferred pass), a clearcoated emissive quad, a half
    transparent quad in front (blended, drawn after the deferred pass) and a sun."""
    from usdsparkle.core.params import SparkleParams

    floor = quad(12.0, prim_path="/Floor", material="/Floor")
    box = cube(1.0, prim_path="/Box", material="/Sparkle")
    box.local_to_world = translate((0.5, 0.0, 0.5))
    coat = quad(1.2, prim_path="/Coat", material="/Coat")
    coat.local_to_world = translate((-1.5, 0.5, 0.3))
    glass = quad(1.5, prim_path="/Glass", material="/Glass")
    glass.local_to_world = translate((-0.3, -1.5, 1.2))
    materials = [sparkle_material("/Floor", sparkle=None, roughness=0.6),
                 sparkle_material("/Sparkle", SparkleParams()),
                 sparkle_material("/Coat", sparkle=None, clearcoat=0.8, clearcoatRoughness=0.1,
                                  emissiveColor=(0.02, 0.01, 0.0)),
                 sparkle_material("/Glass", sparkle=None, opacity=0.5)]
    lights = _field(TILED_MIN_LIGHTS + 24, spread=8.0) + [
        LightData("/Sun", "distant", (0.5, 0.5, 0.4), direction=(0.3, 0.4, -1.0), angle=1.0)]
    return scene_with([floor, box, coat, glass], materials, lights, eye=(0.0, -5.0, 4.0))


def test_deferred_tile_lights_give_the_forward_image():
    """Deferring the base-shading draws' tile lights to one screen pass (after the other
    opaque draws, before the blended ones) changes no pixel beyond float rounding: behind
    a forward draw, under a blended one, with a clearcoat, emission and a sun."""
    scene = _deferred_mix_scene()
    forward = Renderer(160, 90, light_merge=0.3, deferred_lights=False)
    deferred = Renderer(160, 90, light_merge=0.3)
    try:
        a, b = forward.render(scene)["beauty"], deferred.render(scene)["beauty"]
        assert deferred.stats.deferred_draws == 2  # the floor and the coated quad
        assert forward.stats.tile_draws == deferred.stats.tile_draws > 8
        assert forward.stats.deferred_draws == 0
        rows = deferred.render_rows(scene, 0, 40)["beauty"]
        # with the AOVs' targets bound, the G-buffer follows them: the same beauty
        with_aovs = deferred.render(scene, aovs=("beauty", "sparkle", "normal", "depth"))
        plain = forward.render(scene, aovs=("beauty", "sparkle", "normal", "depth"))
        assert deferred.stats.deferred_draws == 2
    finally:
        forward.release()
        deferred.release()
    assert (a[..., 3] > 0).mean() > 0.5
    np.testing.assert_allclose(b, a, rtol=1e-5, atol=1e-6 * float(a.max()))
    np.testing.assert_array_equal(rows, b[:40])  # strips are the image, row for row
    np.testing.assert_array_equal(with_aovs["beauty"], b)
    for aov in ("sparkle", "normal", "depth"):
        np.testing.assert_array_equal(with_aovs[aov], plain[aov])


def test_each_pixel_loops_over_its_own_tiles_list():
    """The shader's trip count (counted per fragment) is, summed over the covered pixels, the
    length of the list of each pixel's tile as cut here from the same cells: the fragment
    finds its tile and stops at its list's end. Reaches short enough that the lists differ."""
    lights = _field(40, spread=12.0)
    scene = _floor_scene(lights)
    w, h = 160, 90
    r = Renderer(w, h, light_cutoff=0.05, light_merge=0.0, count_light_iterations=True)
    try:
        image = r.render(scene)["beauty"]
        camera = scene.camera
        lo, hi = np.array([-6.0, -6.0, 0.0]), np.array([6.0, 6.0, 0.0])
        near, far = clip_range(camera, lo, hi)
        tiles = draw_tiles(camera, projection(camera, w, h, near, far), view_rotation(camera),
                           (w, h), lo, hi)
        lists = cut(r._tree, np.array([t.lo for t in tiles]), np.array([t.hi for t in tiles]),
                    camera_frame(camera), np.asarray(camera.position), 0.0)
        covered = image[::-1, :, 3] > 0  # rows bottom-up, as the tiles' rectangles
        lengths = [len(ids) for ids in lists]
        expected = sum(int(covered[t.rect[1]:t.rect[1] + t.rect[3],
                                   t.rect[0]:t.rect[0] + t.rect[2]].sum()) * n
                       for t, n in zip(tiles, lengths))
        assert covered.sum() > 0.5 * w * h
        assert min(lengths) < 0.6 * max(lengths)  # the lists differ from tile to tile
        assert r.stats.light_iterations == expected
        assert r.stats.draw_calls == 1 and r.stats.tile_draws == len(tiles)
    finally:
        r.release()


def test_a_renderer_grows_its_light_buffers_for_longer_lists():
    """A renderer that drew short lists, then a frame with longer ones (its buffers grow):
    the image of a fresh renderer."""
    small = _floor_scene(_field(TILED_MIN_LIGHTS + 2))
    large = _floor_scene(_field(90, spread=12.0))
    reused, fresh = Renderer(160, 90), Renderer(160, 90)
    try:
        reused.render(small)
        before = reused._light_buffers["lists"].size
        image = reused.render(large)["beauty"]
        assert reused._light_buffers["lists"].size > before
        np.testing.assert_array_equal(image, fresh.render(large)["beauty"])
    finally:
        reused.release()
        fresh.release()


def test_few_lights_compile_no_tiles():
    scene = _floor_scene(_field(TILED_MIN_LIGHTS))
    r = Renderer(64, 36)
    try:
        r.render(scene)
        assert r.stats.tile_draws == 0
        assert r.stats.variant_keys[0].lights[0] == TILED_MIN_LIGHTS
        assert not r.stats.variant_keys[0].light_tiles
    finally:
        r.release()


def test_bad_merge_ratios_are_refused(tmp_path):
    from click.testing import CliRunner

    from usdsparkle_cli.main import cli

    assert 0.0 < LIGHT_MERGE < 1.0 and LIGHT_CUTOFF_MAX_ERROR > 0.0
    for value in (1.0, -0.1, float("nan")):
        with pytest.raises(ValueError, match="light merge"):
            Renderer(8, 8, light_merge=value)
    from pathlib import Path
    scene = str(Path(__file__).resolve().parents[1] / "samples" / "paper" / "plane_3light.usda")
    out = tmp_path / "f.exr"
    for value in ("1", "-0.5", "inf"):
        bad = CliRunner().invoke(cli, ["render", scene, "-o", str(out), "--light-merge", value])
        assert bad.exit_code == 2 and "--light-merge" in bad.output and not out.exists(), value
        bad = CliRunner().invoke(cli, ["bench", scene, "--light-merge", value])
        assert bad.exit_code == 2 and "--light-merge" in bad.output, value
    bad = CliRunner().invoke(cli, ["bench", scene, "--light-study", "0.001:1.5"])
    assert bad.exit_code == 2 and "--light-study" in bad.output


def test_the_deferred_pass_covers_only_its_draws_tiles():
    """The screen pass is scissored to the bounding rectangle of the tiles its draws cover
    (within the caller's scissor): none where no deferred draw has a cell."""
    from usdsparkle.render.light_clusters import TileGrid
    from usdsparkle.render.renderer import _covered_rect

    def grid(column, row, columns, rows):
        return TileGrid(0, column, row, columns, rows, False, columns * rows, 1.0)

    # tiles of 10 samples on a 95 x 52 target: the last column and row are cut short
    assert _covered_rect([grid(2, 1, 3, 2), grid(4, 0, 2, 1)], 10, (95, 52), None) == \
        (20, 0, 40, 30)
    assert _covered_rect([grid(8, 4, 2, 2)], 10, (95, 52), None) == (80, 40, 15, 12)
    assert _covered_rect([grid(2, 1, 3, 2)], 10, (95, 52), (0, 15, 95, 5)) == (20, 15, 30, 5)
    assert _covered_rect([grid(2, 1, 3, 2)], 10, (95, 52), (0, 40, 95, 12)) is None
    assert _covered_rect([], 10, (95, 52), None) is None
