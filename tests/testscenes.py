"""Procedural scenes built from numpy alone (no USD) for the tests: a quad, a cube, a UV sphere.

Also an example of the `Scene` contract (usdsparkle/scene/types.py).
"""
from __future__ import annotations

import numpy as np

from usdsparkle.core.params import SparkleParams
from usdsparkle.scene.types import (CameraData, LightData, MaterialData, MeshItem, Scene,
                                    TextureRef, look_at)


def translate(t) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = t
    return m


def quad(size: float = 1.0, prim_path: str = "/Quad", material: str | None = "/Mat",
         with_uvs: bool = True) -> MeshItem:
    """A square in the local XY plane facing +Z, side `size` metres, centred at the origin."""
    h = size / 2
    positions = np.array([[-h, -h, 0], [h, -h, 0], [h, h, 0], [-h, h, 0]], dtype=np.float64)
    normals = np.tile(np.float32([0, 0, 1]), (4, 1))
    tangents = np.tile(np.float32([1, 0, 0]), (4, 1))
    uvs = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=np.float32) if with_uvs else None
    indices = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32)
    return MeshItem(prim_path, positions, normals, tangents, indices, np.eye(4), material, uvs)


def cube(size: float = 1.0, prim_path: str = "/Cube", material: str | None = "/Mat") -> MeshItem:
    """An axis-aligned cube with flat normals (24 vertices, 12 triangles)."""
    h = size / 2
    faces = []
    for axis in range(3):
        for sign in (1.0, -1.0):
            n = np.zeros(3)
            n[axis] = sign
            u = np.zeros(3)
            u[(axis + 1) % 3] = 1.0
            v = np.cross(n, u)
            corners = [n * h + (a * u + b * v) * h for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
            faces.append((corners, n, u))
    positions = np.array([c for f in faces for c in f[0]], dtype=np.float64)
    normals = np.array([f[1] for f in faces for _ in range(4)], dtype=np.float32)
    tangents = np.array([f[2] for f in faces for _ in range(4)], dtype=np.float32)
    uvs = np.tile(np.float32([[0, 0], [1, 0], [1, 1], [0, 1]]), (6, 1))
    base = np.arange(6, dtype=np.uint32)[:, None] * 4
    indices = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]]).astype(np.uint32)
    return MeshItem(prim_path, positions, normals, tangents, indices, np.eye(4), material, uvs)


def uv_sphere(radius: float = 0.5, rings: int = 24, segments: int = 48,
              prim_path: str = "/Sphere", material: str | None = "/Mat") -> MeshItem:
    """A UV sphere with smooth normals and tangents along increasing longitude."""
    theta = np.linspace(0, np.pi, rings + 1)
    phi = np.linspace(0, 2 * np.pi, segments + 1)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    n = np.stack([np.sin(t) * np.cos(p), np.cos(t), -np.sin(t) * np.sin(p)], axis=-1).reshape(-1, 3)
    tan = np.stack([-np.sin(p), np.zeros_like(p), -np.cos(p)], axis=-1).reshape(-1, 3)
    uvs = np.stack([p / (2 * np.pi), 1 - t / np.pi], axis=-1).reshape(-1, 2)
    r, s = np.meshgrid(np.arange(rings), np.arange(segments), indexing="ij")
    a = (r * (segments + 1) + s).ravel()
    b = a + segments + 1
    indices = np.concatenate([np.stack([a, b, a + 1], 1), np.stack([a + 1, b, b + 1], 1)])
    return MeshItem(prim_path, n * radius, n.astype(np.float32), tan.astype(np.float32),
                    indices.astype(np.uint32), np.eye(4), material, uvs.astype(np.float32))


def sparkle_material(path: str = "/Mat", sparkle: SparkleParams | None = SparkleParams(),
                     **inputs) -> MaterialData:
    base = {"diffuseColor": (0.05, 0.05, 0.06), "roughness": 0.35, "metallic": 0.0}
    base.update(inputs)
    return MaterialData(path, inputs=base, sparkle=sparkle)


def scene_with(meshes: list[MeshItem], materials: list[MaterialData], lights: list[LightData],
               eye=(0.0, 0.0, 2.0), target=(0.0, 0.0, 0.0), offset=(0.0, 0.0, 0.0),
               focal_length: float = 0.05) -> Scene:
    """A Scene; `offset` translates every item, light and the camera (precision tests)."""
    offset = np.asarray(offset, dtype=np.float64)
    moved = []
    for m in meshes:
        m.local_to_world = translate(offset) @ m.local_to_world
        moved.append(m)
    shifted_lights = []
    for light in lights:
        light.position = tuple(np.asarray(light.position, float) + offset)
        shifted_lights.append(light)
    camera = CameraData("/Camera", look_at(np.asarray(eye) + offset, np.asarray(target) + offset),
                        focal_length=focal_length, horizontal_aperture=0.036,
                        vertical_aperture=0.036, near=0.01, far=1000.0)
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for m in moved:
        pts = (m.local_to_world @ np.c_[m.positions, np.ones(len(m.positions))].T).T[:, :3]
        lo, hi = np.minimum(lo, pts.min(0)), np.maximum(hi, pts.max(0))
    return Scene("<memory>", 0.0, 1.0, "Y", camera, moved, {m.path: m for m in materials},
                 shifted_lights, tuple(lo), tuple(hi))


def sparkle_quad_scene(params: SparkleParams | None = SparkleParams(), lights=None,
                       offset=(0.0, 0.0, 0.0), **material_inputs) -> Scene:
    """A 1 m sparkle quad facing a camera 1.5 m away, lit by a sphere light near the camera."""
    if lights is None:
        lights = [LightData("/Light", "sphere", (30.0, 30.0, 30.0), position=(0.3, 0.4, 1.5),
                            radius=0.05)]
    return scene_with([quad()], [sparkle_material(sparkle=params, **material_inputs)], lights,
                      eye=(0.0, 0.0, 1.5), offset=offset)


__all__ = ["translate", "look_at", "quad", "cube", "uv_sphere", "sparkle_material", "scene_with",
           "sparkle_quad_scene", "TextureRef"]
