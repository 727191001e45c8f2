"""UsdSkel: the skinned points (and normals) of a mesh at a time, for the mesh reader.

usd-core's UsdSkel cache and query objects give what USD defines: the skinning transforms of
the bound skeleton's animation (`UsdSkelSkeletonQuery.ComputeSkinningTransforms`, joint-local
animation through the skeleton's topology, relative to the bind pose), the joint influences
and geomBindTransform of each skinned prim (`UsdSkelSkinningQuery`) and the blend-shape
weights (`UsdSkelAnimQuery.ComputeBlendShapeWeights`, `UsdSkelBlendShapeQuery` for in-betweens
and point offsets). The deformation itself is numpy, vectorised over points:

1. blend shapes: p += sum_s w_s offset_s (sparse shapes through their point indices);
2. linear blend skinning in skeleton space, USD's row-vector convention:
   p_skel = [p, 1] geomBind (sum_k w_k X_{j_k});
3. into the mesh's local space, where the loader keeps every mesh:
   p_local = p_skel skelLocalToWorld inverse(meshLocalToWorld).

Normals take the inverse transpose of the same per-point 3x3 blend, then are renormalised.
The rotation part of that blend (its polar decomposition), inverted, takes directions at a
deformed point back to the rest pose: the sparkle evaluates its object-space normal and view
there, so the flakes keep their place and orientation on the skin. Everything is in stage
units; the mesh reader converts to metres after.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pxr import Usd, UsdGeom, UsdSkel


def _matrices(values) -> np.ndarray:
    """A VtMatrix4dArray (or list of Gf.Matrix4d) as (N, 4, 4) float64."""
    return np.array([np.array(m, dtype=np.float64) for m in values]).reshape(-1, 4, 4)


def rotation_quaternions(linear: np.ndarray) -> np.ndarray:
    """(N, 4) unit quaternions (x, y, z, w) of the rotations nearest (N, 3, 3) column-
    convention linear maps (polar decomposition through the SVD, reflections removed)."""
    u, _, vt = np.linalg.svd(linear)
    flip = np.linalg.det(u @ vt) < 0
    u[flip, :, -1] *= -1.0
    r = u @ vt
    trace = r[:, 0, 0] + r[:, 1, 1] + r[:, 2, 2]
    q = np.empty((len(r), 4))
    # The largest of w, x, y, z picks the stable formula for each matrix.
    cases = np.argmax(np.stack([trace, r[:, 0, 0], r[:, 1, 1], r[:, 2, 2]], 1), axis=1)
    for case in range(4):
        m = r[cases == case]
        if not len(m):
            continue
        if case == 0:
            s = 2.0 * np.sqrt(np.maximum(1.0 + m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2], 1e-300))
            out = [(m[:, 2, 1] - m[:, 1, 2]) / s, (m[:, 0, 2] - m[:, 2, 0]) / s,
                   (m[:, 1, 0] - m[:, 0, 1]) / s, 0.25 * s]
        else:
            i = case - 1
            j, k = (i + 1) % 3, (i + 2) % 3
            s = 2.0 * np.sqrt(np.maximum(1.0 + m[:, i, i] - m[:, j, j] - m[:, k, k], 1e-300))
            out = [None] * 4
            out[i] = 0.25 * s
            out[j] = (m[:, j, i] + m[:, i, j]) / s
            out[k] = (m[:, k, i] + m[:, i, k]) / s
            out[3] = (m[:, k, j] - m[:, j, k]) / s
        q[cases == case] = np.stack(out, 1)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _animated_xforms(prim: Usd.Prim) -> bool:
    """Whether the local-to-world transform of `prim` may change over time."""
    while prim and not prim.IsPseudoRoot():
        if prim.IsA(UsdGeom.Xformable) and UsdGeom.Xformable(prim).TransformMightBeTimeVarying():
            return True
        prim = prim.GetParent()
    return False


@dataclass
class Deformation:
    """Skinned points of one mesh at one time (stage units, the mesh's local space) and the
    per-point 3x3 matrices (row-vector convention) that carry its normals."""

    points: np.ndarray  # (N, 3) float64
    normal_matrices: np.ndarray  # (N, 3, 3) float64
    # (N, 4) unit quaternions (x, y, z, w): directions at the deformed point -> rest pose
    rest_rotations: np.ndarray | None = None
    warnings: list[str] = field(default_factory=list)


class SkinnedMesh:
    """One skinning target: its skeleton query, skinning query and blend shapes."""

    def __init__(self, prim: Usd.Prim, skel_query: UsdSkel.SkeletonQuery,
                 skinning_query: UsdSkel.SkinningQuery):
        self.prim = prim
        self.path = str(prim.GetPath())
        self.skel_query = skel_query
        self.skinning_query = skinning_query
        self.skeleton_prim = skel_query.GetSkeleton().GetPrim()
        self.setup_warnings: list[str] = []
        method = str(skinning_query.GetSkinningMethod() or "classicLinear")
        if method != "classicLinear":
            self.setup_warnings.append(f"{self.path}: skel:skinningMethod {method} drawn with "
                                       f"linear blend skinning")
        # The mesh's own skel:joints order, mapped to the skeleton's (None: the same order).
        self._joint_map = None
        mesh_joints = skinning_query.GetJointOrder()
        if mesh_joints:
            skel_joints = {str(j): i for i, j in enumerate(skel_query.GetJointOrder())}
            missing = [str(j) for j in mesh_joints if str(j) not in skel_joints]
            if missing:
                self.setup_warnings.append(f"{self.path}: skel:joints {missing[:3]} are not in "
                                           f"{self.skeleton_prim.GetPath()}; their weight is "
                                           f"given to the root joint")
            self._joint_map = np.array([skel_joints.get(str(j), 0) for j in mesh_joints],
                                       dtype=np.int64)
        anim = skel_query.GetAnimQuery()
        self._anim = anim if anim and anim.GetPrim() else None
        self._blend = None
        if skinning_query.HasBlendShapes() and self._anim is not None:
            self._blend = UsdSkel.BlendShapeQuery(UsdSkel.BindingAPI(prim))
            anim_order = {str(n): i for i, n in enumerate(self._anim.GetBlendShapeOrder())}
            mesh_order = [str(n) for n in skinning_query.GetBlendShapeOrder()]
            self._blend_map = np.array([anim_order.get(n, -1) for n in mesh_order], np.int64)
            self._blend_points = [np.asarray(ix, np.int64)
                                  for ix in self._blend.ComputeBlendShapePointIndices()]
            self._blend_offsets = [np.asarray(o, np.float64).reshape(-1, 3)
                                   for o in self._blend.ComputeSubShapePointOffsets()]
        animated = self._anim is not None and (
            self._anim.JointTransformsMightBeTimeVarying()
            or self._anim.BlendShapeWeightsMightBeTimeVarying())
        self.time_varying = bool(animated or _animated_xforms(prim)
                                 or _animated_xforms(self.skeleton_prim)
                                 or len(skinning_query.GetTimeSamples()) > 1)

    def _apply_blend_shapes(self, points: np.ndarray, tc: Usd.TimeCode) -> np.ndarray:
        anim_weights = np.asarray(self._anim.ComputeBlendShapeWeights(tc), np.float32)
        weights = np.where(self._blend_map >= 0,
                           anim_weights[np.clip(self._blend_map, 0, max(len(anim_weights) - 1,
                                                                        0))]
                           if len(anim_weights) else 0.0, 0.0).astype(np.float32)
        sub_weights, shape_indices, sub_indices = self._blend.ComputeSubShapeWeights(
            weights.tolist())
        out = np.array(points, dtype=np.float64, copy=True)
        for w, shape, sub in zip(sub_weights, shape_indices, sub_indices):
            if w == 0.0:
                continue
            offsets = self._blend_offsets[sub]
            index = self._blend_points[shape]
            if len(index):
                keep = index < len(out)
                out[index[keep]] += float(w) * offsets[:len(index)][keep]
            elif len(offsets) == len(out):
                out += float(w) * offsets
        return out

    def deform(self, points: np.ndarray, tc: Usd.TimeCode) -> Deformation:
        """The mesh's `points` (stage units, (N, 3)) skinned at `tc`."""
        warnings = list(self.setup_warnings)
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        n = len(points)
        if self._blend is not None:
            points = self._apply_blend_shapes(points, tc)
        xforms = _matrices(self.skel_query.ComputeSkinningTransforms(tc))
        if self._joint_map is not None:
            xforms = xforms[self._joint_map]
        indices, weights = self.skinning_query.ComputeJointInfluences(tc)
        k = max(int(self.skinning_query.GetNumInfluencesPerComponent()), 1)
        indices = np.asarray(indices, np.int64).reshape(-1, k)
        weights = np.asarray(weights, np.float64).reshape(-1, k)
        if len(indices) == 1 and n != 1:  # rigid (constant) influences
            indices = np.broadcast_to(indices, (n, k))
            weights = np.broadcast_to(weights, (n, k))
        if len(indices) != n or not len(xforms):
            warnings.append(f"{self.path}: {len(indices)} joint influences for {n} points; "
                            f"drawn unskinned")
            return Deformation(points, np.broadcast_to(np.eye(3), (n, 3, 3)), warnings)
        bad = (indices < 0) | (indices >= len(xforms))
        if bad.any():
            warnings.append(f"{self.path}: {int(bad.sum())} joint indices outside the "
                            f"{len(xforms)} joints ignored")
            weights = np.where(bad, 0.0, weights)
            indices = np.where(bad, 0, indices)
        total = weights.sum(axis=1, keepdims=True)
        weights = np.divide(weights, total, out=np.zeros_like(weights), where=total > 0)
        blend = np.einsum("nk,nkij->nij", weights, xforms[indices])  # (N, 4, 4)
        unweighted = total[:, 0] <= 0
        if unweighted.any():  # no influence at all: the bind pose
            blend[unweighted] = np.eye(4)
        bind = np.array(self.skinning_query.GetGeomBindTransform(tc), dtype=np.float64)
        skel_world = np.array(UsdGeom.Xformable(self.skeleton_prim)
                              .ComputeLocalToWorldTransform(tc), dtype=np.float64)
        mesh_world = np.array(UsdGeom.Xformable(self.prim).ComputeLocalToWorldTransform(tc),
                              dtype=np.float64)
        try:
            to_local = skel_world @ np.linalg.inv(mesh_world)
        except np.linalg.LinAlgError:
            to_local = skel_world @ np.linalg.pinv(mesh_world)
        # Row vectors: p_local = [p, 1] bind blend_n to_local.
        full = bind[None] @ blend @ to_local[None]
        skinned = np.einsum("ni,nij->nj", np.c_[points, np.ones(n)], full)[:, :3]
        linear = full[:, :3, :3]
        try:
            normal_matrices = np.transpose(np.linalg.inv(linear), (0, 2, 1))
        except np.linalg.LinAlgError:
            normal_matrices = np.transpose(np.linalg.pinv(linear), (0, 2, 1))
        # Column convention: deformed = A rest with A = linear^T; back to rest: R(A)^T.
        rest = rotation_quaternions(np.transpose(linear, (0, 2, 1)))
        rest[:, :3] *= -1.0  # the conjugate quaternion: the inverse rotation
        return Deformation(skinned, normal_matrices, rest, warnings)


class SkelBindings:
    """Every skinning target on the stage, found once through a UsdSkel.Cache."""

    def __init__(self, stage: Usd.Stage):
        self._targets: dict[str, SkinnedMesh] = {}
        predicate = Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)
        roots = [p for p in stage.Traverse() if p.IsA(UsdSkel.Root)]
        if not roots:
            return
        cache = UsdSkel.Cache()
        for prim in roots:
            root = UsdSkel.Root(prim)
            cache.Populate(root, predicate)
            for binding in cache.ComputeSkelBindings(root, predicate):
                skeleton = binding.GetSkeleton()
                query = cache.GetSkelQuery(skeleton)
                if not query:
                    continue
                for target in binding.GetSkinningTargets():
                    target_prim = target.GetPrim()
                    if target_prim.IsA(UsdGeom.Mesh) and target.HasJointInfluences():
                        self._targets[str(target_prim.GetPath())] = SkinnedMesh(
                            target_prim, query, target)

    def get(self, prim: Usd.Prim) -> SkinnedMesh | None:
        return self._targets.get(str(prim.GetPath()))

    def __len__(self) -> int:
        return len(self._targets)
