"""Visibility buffer: which triangle each sample sees and where, for the float64 reference.

`render_visibility(scene, width, height, ssaa=1)` rasterises the scene with the same camera,
projection, camera-relative transforms, culling and depth test as `Renderer`, at the sample
resolution (width*ssaa x height*ssaa, sample = pixel centre of that grid, row 0 at the top),
and returns numpy arrays of that size:

- `item`      (H, W) int32: index into scene.meshes, -1 where no surface was hit
- `instance`  (H, W) int32: instance index (0 for a plain prim)
- `triangle`  (H, W) int32: row of MeshItem.indices
- `barycentrics` (H, W, 3) float32: weights of the triangle's three vertices, perspective
  correct, so P_local = sum b_k * positions[indices[triangle, k]] rebuilds the sample in float64
- `position`  (H, W, 3) float32: the interpolated instance-space position the shader used

Opacity cut-outs are not applied here (every triangle is opaque to this pass).
"""
from __future__ import annotations

import moderngl
import numpy as np

from ..scene.types import Scene
from .camera import clip_range, projection, view_rotation
from .context import gl_context
from .gpu_mesh import GpuMeshCache
from .variants import CompiledProgram, compile_program

_PROGRAM: dict[int, CompiledProgram] = {}


def _program(ctx: moderngl.Context) -> CompiledProgram:
    if id(ctx) not in _PROGRAM:
        _PROGRAM[id(ctx)] = compile_program(ctx, "visibility.vert.glsl", "visibility.frag.glsl",
                                            {}, geometry="visibility.geom.glsl")
    return _PROGRAM[id(ctx)]


def render_visibility(scene: Scene, width: int, height: int, ssaa: int = 1,
                      meshes: GpuMeshCache | None = None) -> dict[str, np.ndarray]:
    """Per-sample ids, barycentrics and positions (see the module doc). `meshes`: a GPU
    geometry cache to draw from (a renderer's; the viewer's picking), else a temporary one."""
    ctx = gl_context()
    program = _program(ctx).program
    w, h = width * ssaa, height * ssaa
    ids = ctx.texture((w, h), 4, dtype="i4")
    bary = ctx.texture((w, h), 4, dtype="f4")
    pos = ctx.texture((w, h), 4, dtype="f4")
    depth = ctx.depth_renderbuffer((w, h))
    fbo = ctx.framebuffer(color_attachments=[ids, bary, pos], depth_attachment=depth)
    own_meshes = meshes is None
    meshes = GpuMeshCache(ctx) if own_meshes else meshes
    meshes.begin_frame()
    try:
        fbo.use()
        fbo.viewport = (0, 0, w, h)
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        draws = []
        lo, hi = np.asarray(scene.bounds_min, float), np.asarray(scene.bounds_max, float)
        for index, item in enumerate(scene.meshes):
            if len(item.indices) == 0:
                continue
            mesh = meshes.get(item)
            blo, bhi = mesh.update_instances(item, scene.camera)
            lo, hi = np.minimum(lo, blo), np.maximum(hi, bhi)
            draws.append((index, item, mesh))
        near, far = clip_range(scene.camera, lo, hi)
        program["u_projection"].write(np.asarray(
            projection(scene.camera, w, h, near, far).T, np.float32).tobytes())
        program["u_viewRotation"].write(np.asarray(view_rotation(scene.camera).T,
                                                   np.float32).tobytes())
        ctx.enable(moderngl.DEPTH_TEST)
        for index, item, mesh in draws:
            program["u_centre"].value = tuple(float(c) for c in mesh.centre)
            program["u_itemIndex"].value = index
            mesh.set_culling(item.double_sided)
            vao = mesh.vertex_array(program, tangents=False, uvs=False, colors=False)
            vao.render(moderngl.TRIANGLES, instances=mesh.instance_count)
        ctx.disable(moderngl.CULL_FACE)
        ctx.front_face = "ccw"
        id_data = np.frombuffer(ids.read(), dtype=np.int32).reshape(h, w, 4)[::-1]
        bary_data = np.frombuffer(bary.read(), dtype=np.float32).reshape(h, w, 4)[::-1]
        pos_data = np.frombuffer(pos.read(), dtype=np.float32).reshape(h, w, 4)[::-1]
    finally:
        for obj in (fbo, ids, bary, pos, depth):
            obj.release()
        if own_meshes:
            meshes.release()
    hit = id_data[..., 3] == 1
    return {
        "item": np.where(hit, id_data[..., 0], -1).astype(np.int32),
        "instance": np.where(hit, id_data[..., 1], 0).astype(np.int32),
        "triangle": np.where(hit, id_data[..., 2], 0).astype(np.int32),
        "barycentrics": np.ascontiguousarray(bary_data[..., :3]),
        "position": np.ascontiguousarray(pos_data[..., :3]),
    }
