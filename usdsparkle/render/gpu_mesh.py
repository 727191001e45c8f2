"""Mesh buffers on the GPU, uploaded once per set of geometry arrays and only as far as
variants need them.

Positions are uploaded relative to the item's centre (the middle of its local bounds) in
float32; the centre goes back in through the float64-composed per-instance matrix, so even
vertices authored far from their prim's origin keep their precision. Tangents, UVs, vertex
colours and primvar-fed inputs are uploaded lazily, the first time a variant that reads them
draws the item.
"""
from __future__ import annotations

import weakref

import moderngl
import numpy as np

from ..scene.light_reach import box_through
from ..scene.types import CameraData, MeshItem
from ..scene import primvar_inputs as primvars
from .camera import camera_relative

INSTANCE_FORMAT = "16f 9f/i"
INSTANCE_ATTRIBUTES = ("in_camrelModel", "in_objectFromWorld")


class GpuGeometry:
    """Vertex and index buffers of one set of geometry arrays, uploaded once: positions,
    normals, indices; tangents, UVs, colours, rest attributes and primvars on first request."""

    _OPTIONAL = {"tangent": "tangents", "uv": "uvs", "color": "colors", "rest": "rest_positions",
                 "restrot": "rest_rotations"}

    def __init__(self, ctx: moderngl.Context, item: MeshItem):
        self.ctx = ctx
        positions = np.asarray(item.positions, dtype=np.float64).reshape(-1, 3)
        if len(positions):
            self.local_min, self.local_max = positions.min(axis=0), positions.max(axis=0)
        else:
            self.local_min = self.local_max = np.zeros(3)
        self.centre = 0.5 * (self.local_min + self.local_max)
        self.vertex_count = len(positions)
        self.index_count = int(np.asarray(item.indices).size)
        self.positions = ctx.buffer(np.ascontiguousarray(positions - self.centre, np.float32))
        self.normals = ctx.buffer(np.ascontiguousarray(item.normals, np.float32).reshape(-1, 3))
        self.indices = ctx.buffer(np.ascontiguousarray(item.indices, np.uint32))
        self.uploads = 3
        # The optional arrays are held here (not the positions: their lifetime keys the cache).
        self._sources = {name: getattr(item, attr, None) for name, attr in self._OPTIONAL.items()}
        self._primvars = dict(item.primvars)
        self._optional: dict[str, moderngl.Buffer] = {}

    def optional_buffer(self, name: str) -> moderngl.Buffer | None:
        """The tangent/uv/color/rest buffer, uploaded on first request (None when absent)."""
        if name in self._optional:
            return self._optional[name]
        data = self._sources[name]
        if data is None:
            return None
        width = {"uv": 2, "restrot": 4}.get(name, 3)
        if name == "rest":  # centred like the positions, so float32 keeps the precision
            data = np.asarray(data, np.float64).reshape(-1, 3) - self.centre
        buf = self.ctx.buffer(np.ascontiguousarray(data, np.float32).reshape(-1, width))
        self._optional[name] = buf
        self.uploads += 1
        return buf

    def primvar_buffer(self, layout: tuple[tuple[str, str], ...]) -> moderngl.Buffer | None:
        """The packed per-vertex primvar inputs (scene/primvar_inputs.py) for `layout`, pairs of
        (input, primvar name), uploaded on first request."""
        key = "pv:" + ",".join(f"{i}={p}" for i, p in layout)
        if key in self._optional:
            return self._optional[key]
        if not layout:
            return None
        columns = {name: primvars.as_input(self._primvars[pv], primvars.PRIMVAR_INPUTS[name])
                   for name, pv in layout}
        buf = self.ctx.buffer(np.ascontiguousarray(primvars.pack(columns, self.vertex_count)))
        self._optional[key] = buf
        self.uploads += 1
        return buf

    def release(self) -> None:
        for buf in (self.positions, self.normals, self.indices, *self._optional.values()):
            buf.release()
        self._optional.clear()

    @property
    def uploaded(self) -> tuple[str, ...]:
        return tuple(sorted(self._optional))


class GpuMesh:
    """One draw's use of a GpuGeometry: its own per-instance matrices and vertex arrays (two
    items that share geometry, e.g. instance proxies, draw in the same frame)."""

    def __init__(self, ctx: moderngl.Context, geometry: GpuGeometry):
        self.ctx = ctx
        self.geometry = geometry
        self.local_min, self.local_max = geometry.local_min, geometry.local_max
        self.centre = geometry.centre
        self.vertex_count = geometry.vertex_count
        self.index_count = geometry.index_count
        self.instances = ctx.buffer(reserve=100 * 4)
        self.instance_count = 0
        self.mirrored = False
        self._vaos: dict[int, moderngl.VertexArray] = {}

    def optional_buffer(self, name: str) -> moderngl.Buffer | None:
        return self.geometry.optional_buffer(name)

    def primvar_buffer(self, layout: tuple[tuple[str, str], ...]) -> moderngl.Buffer | None:
        return self.geometry.primvar_buffer(layout)

    def release(self) -> None:
        """Free this use's instance buffer and vertex arrays (not the shared geometry)."""
        for vao in self._vaos.values():
            vao.release()
        self.instances.release()
        self._vaos.clear()

    @property
    def uploaded(self) -> tuple[str, ...]:
        """Names of the optional buffers on the GPU (tests check what is not uploaded)."""
        return self.geometry.uploaded

    def update_instances(self, item: MeshItem, camera: CameraData) -> tuple[np.ndarray, np.ndarray]:
        """Write the per-instance matrices for this frame; returns world bounds (lo, hi).

        Per instance: camera-relative world-from-centred-object (mat4) and the inverse of the
        linear part (mat3), both composed in float64, cast to float32 after.
        """
        centre = np.eye(4)
        centre[:3, 3] = self.centre
        world = item.world_from_instances()  # (K, 4, 4) world from instance space
        camrel = camera_relative(camera, np.eye(4))[None] @ world @ centre[None]
        linear = world[:, :3, :3]
        try:
            inverse = np.linalg.inv(linear)
        except np.linalg.LinAlgError:
            inverse = np.linalg.pinv(linear)  # degenerate (zero-scale) instances
        data = np.concatenate([camrel.transpose(0, 2, 1).reshape(-1, 16),
                               inverse.transpose(0, 2, 1).reshape(-1, 9)], axis=1)
        raw = np.ascontiguousarray(data, np.float32).tobytes()
        if len(raw) > self.instances.size:
            self.instances.orphan(len(raw))
        self.instances.write(raw)
        self.instance_count = len(world)
        self.mirrored = bool(np.linalg.det(linear[0]) < 0) if len(linear) else False
        return box_through(world, self.local_min, self.local_max)  # as validate's draw_bounds

    def set_culling(self, double_sided: bool) -> None:
        """Cull back faces unless the item is double-sided; the front face follows the winding,
        which a mirroring transform (negative determinant, `update_instances`) turns."""
        if double_sided:
            self.ctx.disable(moderngl.CULL_FACE)
        else:
            self.ctx.enable(moderngl.CULL_FACE)
            self.ctx.cull_face = "back"
        self.ctx.front_face = "cw" if self.mirrored else "ccw"

    def vertex_array(self, program: moderngl.Program, tangents: bool, uvs: bool,
                     colors: bool, primvar_layout: tuple[tuple[str, str], ...] = (),
                     rest: bool = False) -> moderngl.VertexArray:
        """A VAO binding only the attributes the program's variant reads."""
        key = id(program)
        vao = self._vaos.get(key)
        if vao is None:
            geo = self.geometry
            content = [(geo.positions, "3f", "in_position")]
            if program.get("in_normal", None) is not None:
                content.append((geo.normals, "3f", "in_normal"))
            for wanted, name, fmt, attr in ((tangents, "tangent", "3f", "in_tangent"),
                                            (uvs, "uv", "2f", "in_uv"),
                                            (colors, "color", "3f", "in_color"),
                                            (rest, "rest", "3f", "in_restPosition"),
                                            (rest, "restrot", "4f", "in_restRotation")):
                if wanted and program.get(attr, None) is not None:
                    buf = geo.optional_buffer(name)
                    if buf is not None:
                        content.append((buf, fmt, attr))
            if primvar_layout:
                slots = primvars.slot_count(tuple(i for i, _ in primvar_layout))
                buf = geo.primvar_buffer(primvar_layout)
                names = [f"in_pv{k}" for k in range(slots)]
                active = [program.get(n, None) is not None for n in names]
                if buf is not None and any(active):  # skip (16x) slots the compiler dropped
                    fmt = " ".join("4f" if a else "16x" for a in active)
                    content.append((buf, fmt, *(n for n, a in zip(names, active) if a)))
            inst_attrs = [a for a in INSTANCE_ATTRIBUTES if program.get(a, None) is not None]
            if inst_attrs == list(INSTANCE_ATTRIBUTES):
                content.append((self.instances, INSTANCE_FORMAT, *INSTANCE_ATTRIBUTES))
            else:
                content.append((self.instances, "16f 36x/i", "in_camrelModel"))
            vao = self.ctx.vertex_array(program, content, index_buffer=geo.indices,
                                        index_element_size=4)
            self._vaos[key] = vao
        return vao


class GpuMeshCache:
    """Geometry on the GPU per set of geometry arrays, uploaded once.

    A StageScene hands out the same arrays every frame for geometry that is not animated, so
    keying by their identity (weakly: dropped arrays free their buffers) uploads static
    geometry once, while each frame's MeshItems are new objects. `begin_frame()` starts a
    frame: the n-th item of a frame that shares geometry gets the n-th GpuMesh of it.
    `uploads` counts the geometry buffers created so far.
    """

    _ARRAYS = ("positions", "normals", "indices", "tangents", "uvs", "colors", "rest_positions",
               "rest_rotations")

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self._entries: dict[tuple, tuple[list, GpuGeometry, list[GpuMesh]]] = {}
        self._used: dict[tuple, int] = {}
        self._released_uploads = 0

    @property
    def uploads(self) -> int:
        """Geometry buffers uploaded since this cache was made."""
        return self._released_uploads + sum(g.uploads for _, g, _ in self._entries.values())

    def begin_frame(self) -> None:
        self._used.clear()

    def _arrays(self, item: MeshItem) -> list:
        arrays = [getattr(item, name, None) for name in self._ARRAYS]
        arrays += [item.primvars[name] for name in sorted(item.primvars)]
        if not all(a is None or isinstance(a, np.ndarray) for a in arrays):
            return [item]  # plain lists (hand-made scenes): one upload per MeshItem
        return arrays

    def get(self, item: MeshItem) -> GpuMesh:
        arrays = self._arrays(item)
        key = tuple(id(a) for a in arrays) + tuple(sorted(item.primvars))
        found = self._entries.get(key)
        if found is not None and not all(r() is a for r, a in zip(found[0], arrays)):
            self._drop(key)  # ids reused by new arrays after the old ones died
            found = None
        if found is None:
            self._collect()
            refs = [weakref.ref(a) if a is not None else _none for a in arrays]
            found = (refs, GpuGeometry(self.ctx, item), [])
            self._entries[key] = found
        _, geometry, uses = found
        slot = self._used.get(key, 0)
        self._used[key] = slot + 1
        while len(uses) <= slot:
            uses.append(GpuMesh(self.ctx, geometry))
        return uses[slot]

    def _drop(self, key: tuple) -> None:
        _, geometry, uses = self._entries.pop(key)
        for mesh in uses:
            mesh.release()
        self._released_uploads += geometry.uploads
        geometry.release()

    def _collect(self, everything: bool = False) -> None:
        for key, (refs, _, _) in list(self._entries.items()):
            if everything or refs[0]() is None:
                self._drop(key)

    def release(self) -> None:
        """Free every buffer now."""
        self._collect(everything=True)


def _none() -> None:
    """The 'reference' of an absent array."""
    return None
