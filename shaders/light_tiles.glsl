// Per-pixel light lists of a tiled draw (usdsparkle/render/light_clusters.py), compiled only
// with LIGHT_TILED: the fragment finds its screen tile from gl_FragCoord and loops over that
// tile's list of light-tree nodes.
//   u_nodes: the frame's tree nodes, NODE_ROWS (scene/light_reach.py) vec4 each,
//     camera-relative: a leaf's first three rows are a sphere light's (lights.glsl), a
//     representative's four merged_lights.glsl's; row 1's w is every node's reach test (a
//     leaf's reach^2, the copy of its row 2's w), so a leaf's loop trip reads two rows (its
//     third, the axis row, is not read: a node has 4 rows, not 5): each read by a per-pixel
//     index is a gather on llvmpipe. A uniform block: on llvmpipe a per-pixel index into uniform
//     memory costs what a compile-time one does, a storage buffer's twice that.
//   u_tileLists: the frame's tile headers (3 ints a tile: first entry, leaves,
//     representatives) and then the lists' node ids, leaves first.
//   u_tileGrid: this draw's header (first int), first tile column and row, columns;
//   u_tileSize: the tile's edge in samples, rows.
#include "lights.glsl"
layout(std140, binding = 0) uniform LightNodes { vec4 u_nodes[LIGHT_NODE_ROWS]; };
layout(std430, binding = 0) readonly buffer LightTileLists { int u_tileLists[]; };
uniform ivec4 u_tileGrid;
uniform ivec2 u_tileSize;

// This fragment's list in a draw's tile grid (u_tileGrid's layout) of `rows` rows: x its
// first entry, y its leaves, z its representatives (after them).
ivec3 tileListOf(ivec4 grid, int rows) {
    ivec2 t = ivec2(gl_FragCoord.xy) / u_tileSize.x - grid.yz;
    t = clamp(t, ivec2(0), ivec2(grid.w, rows) - 1);
    int h = grid.x + 3 * (t.y * grid.w + t.x);
    return ivec3(u_tileLists[h], u_tileLists[h + 1], u_tileLists[h + 2]);
}

// This fragment's list in this draw's grid.
ivec3 tileList() { return tileListOf(u_tileGrid, u_tileSize.y); }

int tileNode(int k) { return u_tileLists[k]; }

// List entry k, a leaf, as a sphere light at P (L, E); false where P is beyond its reach.
// The one body of every leaf loop (surface.frag.glsl, deferred_lights.frag.glsl).
bool tileLeafLight(int k, vec3 P, out vec3 L, out vec3 E) {
    int j = tileNode(k);
    if (outOfReach(u_nodes[NODE_ROWS * j], u_nodes[NODE_ROWS * j + 1], P)) return false;
    sphereLightRows(u_nodes[NODE_ROWS * j], u_nodes[NODE_ROWS * j + 1], P, L, E);
    return true;
}
