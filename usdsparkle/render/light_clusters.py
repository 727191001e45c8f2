"""Per-pixel light lists over screen tiles (Forward+) with merged far lights (issue 17),
for draws reached by many lights.

The screen is cut into square tiles. Each tiled draw gets, per tile its bounds cover, its
own list of the scene's local sphere/point lights: a cut of a light tree for the tile's cell
(the part of the draw's box inside the tile's frustum, the box clipped by the tile's planes,
as an axis-aligned box in the camera's frame). The draw is ONE pass: its fragment finds its
tile from gl_FragCoord and loops over that tile's list (shaders/light_tiles.glsl). All the
frame's lists are cut in one call, and go to the GPU in one storage buffer per frame (the
tiles' headers, then their node ids); the tree's nodes go in one uniform block.

Far lights merge (lightcuts, Walter et al. 2005, one cut per cell instead of per pixel): the
lights form a binary tree, each node split along its longest axis where the two parts are
tightest (_least_spread_split). Walking it from the root, a node whose spread (the
power-weighted rms distance of its lights from their centroid, their own radii counted) is at
most `merge` times its distance to the cell, and whose bounding radius is at most
MERGE_MAX_RADIUS times that distance, stands for all of them as one representative light at
their power-weighted centroid with their summed power. The shader
(shaders/merged_lights.glsl) corrects a representative's irradiance with its lights'
power-weighted covariance, to second order in their spread, and widens its highlight by their
angular spread: what is left is of third order in spread / distance, which is why the test
is on the spread and not on the radius (a group with one outlying light has a large radius
but a small spread; on the animated sample the spread test gives 5-7% fewer light-loop trips
at the same beauty error). No bound is claimed for the shading as a whole: the bench's light
study measures the beauty error against the uncut render. A draw
merges with `merge` scaled by its narrowest lobe (lobe_merge_scale): on the animated sample
the representatives' error sat on the shiny objects, which mirror each light, while the rough
ground, which takes most pixels, merges at the full ratio. With
`merge` 0 nothing merges: a tile's list holds exactly the lights that can reach its cell, in
the scene's order, so the image is the flat loop's.

The light cutoff (scene/light_reach.py) applies to tree nodes: a node is left out of a cell
that is farther from every one of its lights than the reach of their summed power (below
`cutoff` x E_ref together, so never more than the flat per-light cut leaves out).

Why the nodes sit in a uniform block and only the lists in a storage buffer: on llvmpipe a
light loop whose bound and index are per pixel costs about what the flat loop's compile-time
one does when its light rows come from uniform memory, but twice that when they come from a
storage buffer (probed at 960x540, 64 lights: 370 / 370 / 700 ms). A loop there stops once
every lane of a block has left it, so a pixel pays for its tile's list only. A uniform block
holds 64 KiB: LIGHT_NODE_ROWS rows, so a scene with more than TILED_MAX_LIGHTS local lights
keeps the flat loop. Only draws reached by more than TILED_MIN_LIGHTS local lights are tiled:
other scenes compile and compute none of this. Which draws are tiled is decided in one place,
scene/light_reach.tiles_lights, which validate counts a draw's lights with too.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..scene.types import CameraData, LightData
from ..scene.light_reach import NODE_ROWS, reach_of
from .lights import UNBOUNDED_REACH2, pack_lights
from .variants import has_clearcoat

TILE_COLUMNS = 16         # screen tiles across (square tiles)
# The default merge ratio (a group's spread over its distance): below the largest of the
# bench's light study (docs/benchmarks.md) whose beauty error on the animated sample stays
# within LIGHT_CUTOFF_MAX_ERROR (render/lights.py) for base shading and multigrid, with a
# margin; tests/test_light_culling.py checks it on the first frame.
LIGHT_MERGE = 0.26
# A group never merges for a cell nearer than this times its bounding radius away: the
# representative's correction is a series in the group's extent over its distance.
MERGE_MAX_RADIUS = 0.8
# A draw merges with `merge` x lobe_merge_scale(its narrowest lobe): lobes at least this wide
# (GGX alpha, or the sparkle's Ward sqrt(ax ay)) merge at the full ratio.
MERGE_FULL_ALPHA = 0.5
_MIN_ALPHA = 0.01 ** 2    # shaders/brdf.glsl's MIN_ROUGHNESS, squared: the narrowest GGX lobe


def merge_problem(merge: float) -> str | None:
    """Why `merge` is not a usable merge ratio (None when it is): in [0, 1)."""
    if not (math.isfinite(merge) and 0.0 <= merge < 1.0):
        return ("expected a ratio in [0, 1) of a light group's spread to its distance "
                "(0: no merging)")
    return None


def lobe_merge_scale(alpha: float) -> float:
    """The factor on a draw's merge ratio from the width (GGX alpha) of the narrowest lobe it
    shades with: 1 from MERGE_FULL_ALPHA up, (alpha / MERGE_FULL_ALPHA)^2 below. A
    representative's highlight errs by about the group's angular spread (radius / distance)
    squared over the lobe's width squared, so a shiny surface, which mirrors each light,
    merges only groups that look that much smaller than those a rough ground merges."""
    return min(1.0, (max(float(alpha), 0.0) / MERGE_FULL_ALPHA) ** 2)


def narrowest_lobe(values: dict, varying: set, sparkle_alpha: float | None,
                   glints: bool) -> float:
    """The GGX alpha of the narrowest lobe a draw shades with: the base specular, the
    clearcoat where it is on, the sparkle's Ward lobe (`sparkle_alpha`, None: no sparkle).
    An input fed by a texture or primvar (`varying`) counts as its narrowest possible value;
    a glint method's lobes have no such width (0: nothing merges)."""
    if glints:
        return 0.0

    def alpha(name: str) -> float:
        if name in varying:
            return _MIN_ALPHA
        return min(max(float(values[name]), 0.01), 1.0) ** 2

    lobes = [alpha("roughness")]
    if has_clearcoat(values, varying):
        lobes.append(alpha("clearcoatRoughness"))
    if sparkle_alpha is not None:
        lobes.append(sparkle_alpha)
    return min(lobes)


@dataclass
class LightTree:
    """A binary tree over local lights, world space; nodes 0..n-1 are the lights (leaves)
    in their order, internal nodes follow, the root last."""

    rows: np.ndarray       # (nodes, NODE_ROWS, 4) float32 shader rows: a leaf's first three
                           # as lights.glsl's (the shaders read its first two), a
                           # representative's four as merged_lights.glsl's; row 0's xyz is set
                           # per frame (camera-relative); row 1's w is every node's reach test
                           # (light_tiles.glsl)
    leaves: int
    centre: np.ndarray     # (nodes, 3) float64
    radius: np.ndarray     # (nodes,) every light of the node lies within this of its centre
    spread: np.ndarray     # (nodes,) power-weighted rms distance of its lights from the
                           # centre, their radii counted (0 at a leaf)
    reach: np.ndarray      # (nodes,) reach of the node's summed power (inf: no cutoff)
    left: np.ndarray       # (nodes,) child ids, -1 at a leaf
    right: np.ndarray
    root: int
    key: bytes = b""       # what it was built from (Renderer keeps it while that holds)

    def node_rows(self, camera_position: np.ndarray) -> np.ndarray:
        """Every node's NODE_ROWS shader rows, camera-relative, in node order: the frame's
        node block (a leaf's first three rows are the flat path's, pack_lights)."""
        rows = self.rows.copy()
        rows[:, 0, :3] = self.centre - np.asarray(camera_position, np.float64)
        return rows.reshape(-1, 4)


def tree_key(lights: list[LightData], reaches: list[float], threshold: float) -> bytes:
    return (np.array([[*x.position, *x.radiance, x.radius, r] for x, r in zip(lights, reaches)],
                     np.float64).tobytes() + np.float64(threshold).tobytes())


def _least_spread_split(points: np.ndarray) -> int:
    """Where to split points sorted along an axis: the count of the first part, such that
    the two parts' summed squared distances to their centroids (all coordinates) are least.
    Tighter groups than a median split: on the animated sample 11% fewer light-loop trips
    at merge 0.3 with the radius test of the time, for a relative L1 of 0.391% instead of
    0.374% (480x270); a bottom-up tree (the pair of least merged radius first) gave more
    trips and more error."""
    n = len(points)
    k = np.arange(1, n)[:, None]
    s1, s2 = np.cumsum(points, 0), np.cumsum(points * points, 0)
    first = (s2[:-1] - s1[:-1] ** 2 / k).sum(1)
    rest = ((s2[-1] - s2[:-1]) - (s1[-1] - s1[:-1]) ** 2 / (n - k)).sum(1)
    return int(np.argmin(first + rest)) + 1


def build_tree(lights: list[LightData], reaches: list[float], threshold: float) -> LightTree:
    """The tree of `lights` (sphere/point only) with one reach per light and the cutoff
    irradiance `threshold` they came from (scene/light_reach: reaches_at(lights, threshold);
    0: no cutoff): a node reaches as far as its summed power does at `threshold`."""
    n = len(lights)
    _, packed = pack_lights(lights, np.zeros(3), reaches)
    packed = packed.reshape(n, 3, 4)
    pos = np.array([np.asarray(x.position, np.float64) for x in lights]).reshape(n, 3)
    power = packed[:, 1, :3].astype(np.float64)
    size = np.array([float(x.radius) for x in lights])
    reach = np.array(reaches, np.float64)
    centre, pw, cov = [*pos], [*power], [np.zeros(6)] * n
    radius, spread, node_reach = [0.0] * n, [0.0] * n, [*reach]
    left, right = [-1] * n, [-1] * n

    def node(ids: np.ndarray) -> int:
        if len(ids) == 1:
            return int(ids[0])
        pts = pos[ids]
        axis = int(np.argmax(pts.max(0) - pts.min(0)))
        order = ids[np.argsort(pts[:, axis], kind="stable")]
        half = _least_spread_split(pos[order])
        a, b = node(order[:half]), node(order[half:])
        w = power[ids].sum(1)
        total = float(w.sum())
        c = (w[:, None] * pts).sum(0) / total if total > 0 else pts.mean(0)
        dev = pts - c
        m = ((w if total > 0 else np.ones(len(ids)))[:, None, None]
             * dev[:, :, None] * dev[:, None, :]).sum(0) / (total if total > 0 else len(ids))
        p = power[ids].sum(0)
        centre.append(c)
        pw.append(p)
        cov.append(np.array([m[0, 0], m[1, 1], m[2, 2], m[0, 1], m[0, 2], m[1, 2]]))
        radius.append(float(np.max(np.linalg.norm(dev, axis=1) + size[ids])))
        # a sphere light's own points lie at its radius from its centre: E|x - c|^2 gains r^2
        weights = w / total if total > 0 else np.full(len(ids), 1.0 / len(ids))
        spread.append(math.sqrt(float(np.trace(m)) + float((weights * size[ids] ** 2).sum())))
        node_reach.append(reach_of(float(p.max()), threshold))
        left.append(a)
        right.append(b)
        return len(centre) - 1

    root = node(np.arange(n)) if n else -1
    centre_a = np.array(centre, np.float64).reshape(-1, 3)
    radius_a = np.array(radius, np.float64)
    reach_a = np.array(node_reach, np.float64)
    nodes = len(centre_a)
    rows = np.zeros((nodes, NODE_ROWS, 4), np.float32)
    rows[:n, :3] = packed  # the leaves exactly as the flat path packs them
    rows[n:, 1, :3] = np.array(pw[n:], np.float64).reshape(-1, 3)
    # per-pixel test of a representative: beyond reach + radius of its centre, every one of
    # its lights is beyond the group's reach
    test = np.where(np.isfinite(reach_a), (reach_a + radius_a) ** 2, np.inf)
    # every node's reach test in row 1's w (a leaf's reach^2 is also its row 2's w, as the
    # flat path packs it): the tile loops read two rows of a leaf, not three, and on llvmpipe
    # each row read by a per-pixel index is a gather (the deferred pass 4% faster, animated
    # sample, 960x540)
    rows[n:, 1, 3] = np.minimum(test[n:], UNBOUNDED_REACH2)
    rows[:n, 1, 3] = rows[:n, 2, 3]
    cov_a = np.array(cov, np.float64).reshape(-1, 6)
    rows[n:, 2, :] = cov_a[n:, :4]
    rows[n:, 3, :2] = cov_a[n:, 4:]
    return LightTree(rows, n, centre_a, radius_a, np.array(spread, np.float64), reach_a,
                     np.array(left, int), np.array(right, int), root,
                     tree_key(lights, reaches, threshold))


def camera_frame(camera: CameraData) -> np.ndarray:
    """The camera's orthonormal axes (columns, world space): x right, y up, z backward."""
    m = np.asarray(camera.camera_to_world, np.float64)[:3, :3]
    scale = np.linalg.norm(m, axis=0)
    return m / np.where(scale > 0, scale, 1.0)


@dataclass
class Tile:
    """A screen tile of a draw: its scissor rectangle (x, y, w, h in samples, GL bottom-up)
    and its cell, an axis-aligned box in the camera's frame (camera-relative)."""

    rect: tuple[int, int, int, int]
    lo: np.ndarray
    hi: np.ndarray
    column: int = 0   # the tile's place in the screen's grid of tiles
    row: int = 0


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis (np.cross is several times slower on many small vectors)."""
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx], -1)


def _slack(planes: np.ndarray, p: np.ndarray) -> np.ndarray:
    """n.p + d of planes (..., 4) at points (..., 3) (broadcast): >= 0 inside."""
    return (planes[..., 0] * p[..., 0] + planes[..., 1] * p[..., 1]
            + planes[..., 2] * p[..., 2] + planes[..., 3])


def _ranges(starts: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The integer ranges [starts[g], starts[g] + counts[g]) laid end to end: (g, value)."""
    group = np.repeat(np.arange(len(counts)), counts)
    offset = np.cumsum(counts) - counts
    return group, starts[group] + np.arange(len(group)) - offset[group]


# A box's faces are planes 0..5 (2 axis + 0 at its low side, 1 at its high side): the
# faces of its corners, and of its edges (two faces of different axes).
_CORNER_FACES = np.array([(i, 2 + j, 4 + k) for i in (0, 1) for j in (0, 1) for k in (0, 1)])
_EDGE_FACES = np.array([(2 * a + i, 2 * b + j) for a, b in ((0, 1), (0, 2), (1, 2))
                        for i in (0, 1) for j in (0, 1)])


def frame_tiles(camera: CameraData, proj: np.ndarray, view: np.ndarray,
                samples: tuple[int, int], boxes: list, columns: int | None = None
                ) -> list[list[Tile]]:
    """Per world box (lo, hi) of `boxes`, the tiles it covers, each with its cell: the box
    clipped by the tile's four frustum planes and the near plane, bounded in the camera's
    frame. Tiles a box misses are left out.

    The clipped polytope's vertices are the meeting points of triples of its planes that
    satisfy all of them (within 1e-7 relative). Neighbouring tiles share their boundary
    planes (a tile's right plane is its right neighbour's left one, reversed), so each
    meeting point is solved once per box and boundary, not once per tile: a box's corners,
    its edges and faces where they meet the near plane, the tiles' boundary planes and the
    boundary lines (where a column's and a row's planes meet). A point is then a vertex of
    the tiles of its box's range whose planes it satisfies (a point on a boundary can only
    be one of the two tiles beside it); the test splits into the box's planes (with the
    near plane), a column's two planes and a row's two planes."""
    width, height = samples
    size = tile_size(width, columns)
    nx, ny = -(-width // size), -(-height // size)
    ortho = camera.projection == "orthographic"
    frame = camera_frame(camera)
    to_camera = np.asarray(view, np.float64)  # world axes -> camera space (projection's)
    m = np.linalg.inv(to_camera)
    to_frame = m.T @ frame  # camera space -> the camera's orthonormal frame
    near = proj[2, 3] / (proj[2, 2] - 1.0) if not ortho else 0.0
    n_boxes = len(boxes)
    out: list[list[Tile]] = [[] for _ in range(n_boxes)]
    if n_boxes == 0:
        return out
    eye = np.asarray(camera.position, np.float64)
    rel = np.array([[np.asarray(lo, np.float64), np.asarray(hi, np.float64)]
                    for lo, hi in boxes]).reshape(n_boxes, 2, 3) - eye
    pick = np.array([(a, b, c) for a in (0, 1) for b in (0, 1) for c in (0, 1)])
    corners = np.stack([rel[:, pick[:, 0], 0], rel[:, pick[:, 1], 1], rel[:, pick[:, 2], 2]],
                       -1)  # (boxes, 8, 3)
    cam = corners @ to_camera.T
    in_front = np.full(n_boxes, True) if ortho else np.all(cam[..., 2] < -near, axis=1)
    clip = np.concatenate([cam, np.ones((n_boxes, 8, 1))], -1) @ proj.T
    with np.errstate(divide="ignore", invalid="ignore"):
        ndc = np.where(in_front[:, None, None], clip[..., :2] / clip[..., 3:4], 0.0)
    seen = ~in_front | ~(np.any(ndc.max(1) < -1.0, axis=1) | np.any(ndc.min(1) > 1.0, axis=1))
    if nx == ny == 1:  # one tile, the whole target: the cell of a box in front is the box
        for k in np.flatnonzero(seen & in_front):
            local = corners[k] @ frame
            out[k] = [Tile((0, 0, width, height), local.min(0), local.max(0), 0, 0)]
        seen &= ~in_front
    # the tiles the box's projection can cover (all of them when it crosses the near plane)
    tx = np.clip(((ndc[..., 0] + 1) * 0.5 * width) // size, 0, nx - 1).astype(int)
    ty = np.clip(((ndc[..., 1] + 1) * 0.5 * height) // size, 0, ny - 1).astype(int)
    c0 = np.where(in_front, tx.min(1), 0)
    c1 = np.where(in_front, tx.max(1), nx - 1)
    r0 = np.where(in_front, ty.min(1), 0)
    r1 = np.where(in_front, ty.max(1), ny - 1)
    solved = np.flatnonzero(seen)
    if len(solved) == 0:
        return out
    # the planes (n, d), n.p + d >= 0 inside, camera space: each box's six faces (world box
    # faces: p_world = M p_cam with M = inv(view)), the near plane z <= -near, then the
    # boundaries between columns (x0 of column b, the right side of column b - 1), rows
    face = np.empty((n_boxes, 6, 4))
    face[:, 0::2, :3], face[:, 1::2, :3] = m, -m
    face[:, 0::2, 3], face[:, 1::2, 3] = -rel[:, 0], rel[:, 1]
    w = proj[3]
    bx = 2 * np.minimum(np.arange(nx + 1) * size, width) / width - 1
    by = 2 * np.minimum(np.arange(ny + 1) * size, height) / height - 1
    x_planes = proj[0] - bx[:, None] * w
    y_planes = proj[1] - by[:, None] * w
    near_plane = np.array([0.0, 0.0, -1.0, -near])
    planes = np.concatenate([face.reshape(-1, 4), near_plane[None], x_planes, y_planes])
    at_near, at_x = 6 * n_boxes, 6 * n_boxes + 1
    at_y = at_x + nx + 1
    # the meeting points: their three planes (in the order a tile's planes take: faces,
    # near, x, y), their box, the columns and rows whose tiles they may be a vertex of
    groups = []

    def add(box, triple, cols=None, rows=None):
        groups.append((triple, box, c0[box] if cols is None else np.maximum(cols - 1, c0[box]),
                       c1[box] if cols is None else np.minimum(cols, c1[box]),
                       r0[box] if rows is None else np.maximum(rows - 1, r0[box]),
                       r1[box] if rows is None else np.minimum(rows, r1[box])))

    def each(box, count):  # every box of `box` repeated `count` times, its face ids
        return np.repeat(box, count), 6 * np.repeat(box, count)

    k, f = each(solved, 8)
    add(k, f[:, None] + np.tile(_CORNER_FACES, (len(solved), 1)))
    gx, col = _ranges(c0[solved], c1[solved] - c0[solved] + 2)  # column boundaries
    box_x = solved[gx]
    gy, row = _ranges(r0[solved], r1[solved] - r0[solved] + 2)  # row boundaries
    box_y = solved[gy]
    edges = len(_EDGE_FACES)
    for box, line, at, is_x in ((box_x, col, at_x, True), (box_y, row, at_y, False)):
        k, f = each(box, edges)
        triple = np.c_[f[:, None] + np.tile(_EDGE_FACES, (len(box), 1)),
                       np.repeat(at + line, edges)]
        add(k, triple, *((np.repeat(line, edges), None) if is_x else (None, np.repeat(line, edges))))
        if not ortho:
            k, f = each(box, 6)
            triple = np.c_[f + np.tile(np.arange(6), len(box)), np.full(len(k), at_near),
                           np.repeat(at + line, 6)]
            add(k, triple, *((np.repeat(line, 6), None) if is_x else (None, np.repeat(line, 6))))
    if not ortho:
        k, f = each(solved, edges)
        add(k, np.c_[f[:, None] + np.tile(_EDGE_FACES, (len(solved), 1)),
                     np.full(len(k), at_near)])
    # where a column boundary and a row boundary of a box's range meet
    g, row_x = _ranges(r0[box_x], r1[box_x] - r0[box_x] + 2)
    box_xy, col_xy = box_x[g], col[g]
    k, f = each(box_xy, 6)
    add(k, np.c_[f + np.tile(np.arange(6), len(box_xy)), np.repeat(at_x + col_xy, 6),
                 np.repeat(at_y + row_x, 6)], np.repeat(col_xy, 6), np.repeat(row_x, 6))
    if not ortho:
        add(box_xy, np.c_[np.full(len(box_xy), at_near), at_x + col_xy, at_y + row_x],
            col_xy, row_x)
    triple, box, col_lo, col_hi, row_lo, row_hi = (np.concatenate(x) for x in zip(*groups))
    # each point from its three planes (Cramer's rule: n_i.p = -d_i gives
    # p = -(d1 n2 x n3 + d2 n3 x n1 + d3 n1 x n2) / det), singular triples dropped
    p3 = np.take(planes, triple, axis=0)
    n1, n2, n3 = p3[:, 0, :3], p3[:, 1, :3], p3[:, 2, :3]
    d1, d2, d3 = p3[:, 0, 3:], p3[:, 1, 3:], p3[:, 2, 3:]
    c23, c31, c12 = _cross(n2, n3), _cross(n3, n1), _cross(n1, n2)
    det = np.einsum("qk,qk->q", n1, c23)
    ok = np.abs(det) > 1e-12
    pts = -(d1 * c23 + d2 * c31 + d3 * c12)[ok] / det[ok, None]
    box, col_lo, col_hi, row_lo, row_hi = (x[ok] for x in (box, col_lo, col_hi, row_lo, row_hi))
    size_ = np.abs(pts)
    tol = -1e-7 * (1.0 + np.maximum(np.maximum(size_[:, 0], size_[:, 1]), size_[:, 2]))
    # the box's faces: world coordinate a of a point (m[a].p) against the box's low and
    # high side (its planes (m[a], -lo) and (-m[a], hi), the same sums)
    world = _slack(np.c_[m, np.zeros(3)], pts[:, None])
    inside = np.all(world - np.take(rel[:, 0], box, axis=0) >= tol[:, None], axis=1)
    inside &= np.all(np.take(rel[:, 1], box, axis=0) - world >= tol[:, None], axis=1)
    if not ortho:
        inside &= _slack(near_plane, pts) >= tol
    pts, tol = pts[inside], tol[inside, None]
    box, col_lo, col_hi, row_lo, row_hi = (x[inside] for x in (box, col_lo, col_hi, row_lo, row_hi))
    # the tiles each point is a vertex of: a column whose left plane and right plane (the
    # next boundary's, reversed) it satisfies, and likewise a row
    sx = _slack(x_planes, pts[:, None])
    cols = np.arange(nx)
    in_col = ((sx[:, :-1] >= tol) & (-sx[:, 1:] >= tol) & (cols >= col_lo[:, None])
              & (cols <= col_hi[:, None]))
    sy = _slack(y_planes, pts[:, None])
    rows = np.arange(ny)
    in_row = ((sy[:, :-1] >= tol) & (-sy[:, 1:] >= tol) & (rows >= row_lo[:, None])
              & (rows <= row_hi[:, None]))
    pc, cc = np.nonzero(in_col)
    pr, rr = np.nonzero(in_row)
    per_row = np.bincount(pr, minlength=len(pts))
    first_row = np.cumsum(per_row) - per_row
    entry, step = _ranges(np.zeros(len(pc), int), per_row[pc])
    point = pc[entry]
    tile = (box[point] * ny + rr[first_row[point] + step]) * nx + cc[entry]
    if len(tile) == 0:
        return out
    # each tile's cell: the bounds, in the camera's orthonormal frame (camera space may
    # carry the camera's scale), of its vertices
    order = np.argsort(tile, kind="stable")
    tile, point = tile[order], point[order]
    start = np.flatnonzero(np.r_[True, tile[1:] != tile[:-1]])
    local = pts[point] @ to_frame
    cell_lo = np.minimum.reduceat(local, start)
    cell_hi = np.maximum.reduceat(local, start)
    for j, t in enumerate(tile[start].tolist()):
        k, t = divmod(t, nx * ny)
        r, c = divmod(t, nx)
        x0, y0 = c * size, r * size
        out[k].append(Tile((x0, y0, min(x0 + size, width) - x0, min(y0 + size, height) - y0),
                           cell_lo[j], cell_hi[j], c, r))
    return out


def tile_size(width: int, columns: int | None = None) -> int:
    """The edge of a screen tile in samples, `columns` (default TILE_COLUMNS) across."""
    columns = TILE_COLUMNS if columns is None else columns
    return max(1, -(-int(width) // max(1, int(columns))))


def cut_pairs(tree: LightTree, lo: np.ndarray, hi: np.ndarray, frame: np.ndarray,
              origin: np.ndarray, merge) -> tuple[np.ndarray, np.ndarray]:
    """The cuts of cells [lo[k], hi[k]] (camera frame, camera-relative) as (cell, node)
    pairs sorted by cell, then node id (a cell's leaves, in the scene's order, come before
    its representatives): walking the tree (all cells at once, level by level), a node is
    kept when it is a leaf or its lights' spread is within `merge` (a ratio, or one per
    cell) x its distance to the cell (and its radius within MERGE_MAX_RADIUS x), left out
    when its summed power cannot reach the cell, else its children are visited (module
    doc)."""
    cells_n = len(lo)
    if tree.root < 0 or cells_n == 0:
        return np.zeros(0, int), np.zeros(0, int)
    merge = np.broadcast_to(np.asarray(merge, np.float64), (cells_n,))
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    centre = (tree.centre - origin) @ frame
    children = np.stack([tree.left, tree.right], 1)
    cut_cells, cut_nodes = [], []
    cells = np.arange(cells_n)
    nodes = np.full(cells_n, tree.root)
    # (np.take, np.compress, in place: gathers by fancy or boolean index and fresh
    # temporaries of this size cost several times the arithmetic; the values are the same)
    while len(cells):
        q = np.take(centre, nodes, axis=0)
        gap = np.take(lo, cells, axis=0)  # max(lo - q, 0, q - hi)
        np.maximum(np.subtract(gap, q, out=gap), 0.0, out=gap)
        above = np.take(hi, cells, axis=0)
        np.maximum(gap, np.subtract(q, above, out=above), out=gap)
        d = np.sqrt(np.einsum("ij,ij->i", gap, gap))
        r = tree.radius[nodes]
        drop = d - r >= tree.reach[nodes]
        leaf = tree.left[nodes] < 0
        g = merge[cells]
        accept = (~leaf & (g > 0.0) & (tree.spread[nodes] <= g * d)
                  & (r <= MERGE_MAX_RADIUS * d))
        keep = ~drop & (leaf | accept)
        cut_cells.append(np.compress(keep, cells))
        cut_nodes.append(np.compress(keep, nodes))
        refine = ~drop & ~leaf & ~accept
        cells = np.repeat(np.compress(refine, cells), 2)
        nodes = np.take(children, np.compress(refine, nodes), axis=0).ravel()
    # each (cell, node) once: sorting the keys sorts the pairs
    key = np.concatenate(cut_cells) * len(tree.radius) + np.concatenate(cut_nodes)
    key.sort()
    return np.divmod(key, len(tree.radius))


@dataclass
class TileGrid:
    """One tiled draw's place in the frame's lists: its header's first int, the first
    column and row of the tiles it covers, and how many columns and rows (u_tileGrid)."""

    base: int
    column: int
    row: int
    columns: int
    rows: int
    merged: bool        # some tile of the draw lists a representative (LIGHT_MERGED)
    tiles: int          # tiles with a cell (the draw's box is seen there)
    mean_length: float  # their mean list length (lights + representatives)


def frame_tile_lists(tree: LightTree, draws: list[list[Tile]], frame: np.ndarray,
                     origin: np.ndarray, merges: list[float]
                     ) -> tuple[np.ndarray, list[TileGrid]]:
    """The frame's light lists, one int32 array (shaders/light_tiles.glsl's storage
    buffer), and each draw's TileGrid. Per draw, `draws[k]` are the tiles its box covers
    (frame_tiles) and `merges[k]` its merge ratio; one cut for all cells. The array holds
    every draw's header, 3 ints per tile of its grid's rectangle (row-major: first list
    entry, leaves, representatives; a tile without a cell has none), then the lists."""
    cells = [t for tiles in draws for t in tiles]
    cc, cn = cut_pairs(tree, np.array([t.lo for t in cells]).reshape(-1, 3),
                       np.array([t.hi for t in cells]).reshape(-1, 3), frame, origin,
                       np.repeat(np.asarray(merges, np.float64), [len(t) for t in draws]))
    leaf = cn < tree.leaves
    n_leaves = np.bincount(cc[leaf], minlength=len(cells))
    n_merged = np.bincount(cc[~leaf], minlength=len(cells))
    first = np.searchsorted(cc, np.arange(len(cells)))
    # each draw's grid: the rectangle of columns and rows its tiles span (one tile, listing
    # nothing, for a draw without any), all draws at once
    count = np.array([len(tiles) for tiles in draws], np.int64)
    seen = count > 0
    start = (np.cumsum(count) - count)[seen]
    col = np.array([t.column for t in cells], np.int64)
    row = np.array([t.row for t in cells], np.int64)
    c0, c1, r0, r1 = (np.zeros(len(draws), np.int64) for _ in range(4))
    if len(cells):
        c0[seen], c1[seen] = np.minimum.reduceat(col, start), np.maximum.reduceat(col, start)
        r0[seen], r1[seen] = np.minimum.reduceat(row, start), np.maximum.reduceat(row, start)
    columns, rows = c1 - c0 + 1, r1 - r0 + 1
    size = 3 * columns * rows
    base = np.cumsum(size) - size
    header = np.zeros(int(size.sum()), np.int64)
    header[0::3] = len(header)  # list entries follow the headers
    draw = np.repeat(np.arange(len(draws)), count)
    at = np.take(base, draw) + 3 * ((row - np.take(r0, draw)) * np.take(columns, draw)
                                     + col - np.take(c0, draw))
    header[at] += first
    header[at + 1] = n_leaves
    header[at + 2] = n_merged
    merged = np.zeros(len(draws), bool)
    length = np.zeros(len(draws))
    if len(cells):
        merged[seen] = np.add.reduceat(n_merged, start) > 0
        length[seen] = np.add.reduceat(n_leaves + n_merged, start) / count[seen]  # mean
    grids = [TileGrid(*g) for g in zip(base.tolist(), c0.tolist(), r0.tolist(),
                                       columns.tolist(), rows.tolist(), merged.tolist(),
                                       count.tolist(), length.tolist())]
    data = np.concatenate([header, cn]).astype(np.int32)
    return data, grids
