"""UsdSkel: the skinned points (and normals) of a mesh at a time, for the mesh reader.

usd-core's UsdSkel cache and query objects give what USD defines: the skinning transforms of
the bound skeleton's animation (`UsdSkelSkeletonQuery.ComputeSkinningTransforms`, joint-local
animation through the skeleton's topology, relative to the bind pose), the joint influences
and geomBindTransform of each skinned prim (`UsdSkelSkinningQuery`) and the blend-shape
weights (`UsdSkelAnimQuery.ComputeBlendShapeWeights`, `UsdSkelBlendShapeQuery` for in-betweens
and point offsets). The deformation itself is numpy, vectorised over points:

1. blend shapes: p += sum_s w_s offset_s (sparse shapes through their point indices), and
   the same weights on each sub-shape's normalOffsets for the authored normals (added, then
   carried by the skinning and renormalised, as UsdSkelBlendShapeQuery::ComputeDeformedNormals
   and UsdSkel.BakeSkinning do);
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


def _cofactor(m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3, 3) cofactor matrices (det(M) inv(M)^T) and the (N,) determinants."""
    e = [[m[:, i, j] for j in range(3)] for i in range(3)]
    cof = np.empty_like(m)
    for i in range(3):  # row i of the cofactor matrix: the cross product of the other rows
        j, k = (i + 1) % 3, (i + 2) % 3
        cof[:, i, 0] = e[j][1] * e[k][2] - e[j][2] * e[k][1]
        cof[:, i, 1] = e[j][2] * e[k][0] - e[j][0] * e[k][2]
        cof[:, i, 2] = e[j][0] * e[k][1] - e[j][1] * e[k][0]
    det = e[0][0] * cof[:, 0, 0] + e[0][1] * cof[:, 0, 1] + e[0][2] * cof[:, 0, 2]
    return cof, det


def cofactors(m: np.ndarray) -> np.ndarray:
    """(N, 3, 3) cofactor matrices times the sign of each determinant: det(M) inv(M)^T made
    positive, defined for singular matrices too (a joint scaled to zero) where the inverse is
    not. Normals carried by it keep their side and only lose their length."""
    cof, det = _cofactor(m)
    return cof * np.where(det < 0, -1.0, 1.0)[:, None, None]


POLAR_ITERATIONS = 12  # scaled Newton converges quadratically; most maps stop far earlier


def rotation_quaternions(linear: np.ndarray) -> np.ndarray:
    """(N, 4) unit quaternions (x, y, z, w) of the rotations nearest (N, 3, 3) column-
    convention linear maps: the polar factor by the scaled Newton iteration
    R <- (g R + inv(R)^T / g) / 2, g = |det R|^(-1/3) (Higham), reflections removed; a
    singular or non-finite map gives the identity. About 20x cheaper than an SVD per point."""
    r = np.array(linear, dtype=np.float64, copy=True)
    _, det = _cofactor(r)
    usable = np.isfinite(r).all(axis=(1, 2)) & np.isfinite(det) & (np.abs(det) > 1e-30)
    r[~usable] = np.eye(3)
    r[_cofactor(r)[1] < 0] *= -1.0  # the polar factor of -A is minus A's: a rotation again
    for _ in range(POLAR_ITERATIONS):  # skinning blends are near rotations: 2-3 suffice
        cof, det = _cofactor(r)
        g = np.abs(det) ** (-1.0 / 3.0)
        step = 0.5 * (g[:, None, None] * r + cof / (g * det)[:, None, None])
        converged = float(np.max(np.abs(step - r))) < 1e-12
        r = step
        if converged:
            break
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
    # (N, 3, 3) float64, row vectors: n' ~ n M (renormalised after; zero for a joint scaled
    # to nothing, whose triangles are degenerate anyway)
    normal_matrices: np.ndarray
    # (N, 4) unit quaternions (x, y, z, w): directions at the deformed point -> rest pose
    rest_rotations: np.ndarray | None = None
    # (N, 3) float64: the blend shapes' weighted normalOffsets per point, added to the rest
    # normals before the skinning; None when no shape authors normal offsets
    normal_offsets: np.ndarray | None = None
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
            self._blend_normal_offsets = self._sub_shape_normal_offsets()
        animated = self._anim is not None and (
            self._anim.JointTransformsMightBeTimeVarying()
            or self._anim.BlendShapeWeightsMightBeTimeVarying())
        self.time_varying = bool(animated or _animated_xforms(prim)
                                 or _animated_xforms(self.skeleton_prim)
                                 or len(skinning_query.GetTimeSamples()) > 1)

    def _sub_shape_normal_offsets(self) -> list[np.ndarray] | None:
        """normalOffsets of each sub-shape, in the order of ComputeSubShapePointOffsets (the
        Python binding has no ComputeSubShapeNormalOffsets). The query sorts each shape's
        sub-shapes by weight: in-betweens answer GetInbetween; of the other two, the null
        shape (weight 0) comes before the primary (weight 1). None if nothing is authored."""
        query = self._blend
        out, seen_plain = [], {}
        for sub in range(query.GetNumSubShapes()):
            inbetween = query.GetInbetween(sub)
            values = None
            if inbetween and inbetween.IsDefined():
                values = inbetween.GetNormalOffsets()
            else:
                shape_index = query.GetBlendShapeIndex(sub)
                plain = seen_plain.get(shape_index, 0)
                seen_plain[shape_index] = plain + 1
                shape = query.GetBlendShape(shape_index)
                if plain == 1 and shape:  # the primary shape
                    values = shape.GetNormalOffsetsAttr().Get()
            out.append(np.asarray(values if values is not None else [], np.float64)
                       .reshape(-1, 3))
        return out if any(len(o) for o in out) else None

    def _apply_blend_shapes(self, points: np.ndarray, tc: Usd.TimeCode
                            ) -> tuple[np.ndarray, np.ndarray | None]:
        """The blend-shaped points and the per-point sum of weighted normal offsets."""
        anim_weights = np.asarray(self._anim.ComputeBlendShapeWeights(tc), np.float32)
        weights = np.where(self._blend_map >= 0,
                           anim_weights[np.clip(self._blend_map, 0, max(len(anim_weights) - 1,
                                                                        0))]
                           if len(anim_weights) else 0.0, 0.0).astype(np.float32)
        sub_weights, shape_indices, sub_indices = self._blend.ComputeSubShapeWeights(
            weights.tolist())
        out = np.array(points, dtype=np.float64, copy=True)
        normal_sum = None if self._blend_normal_offsets is None else np.zeros_like(out)
        for w, shape, sub in zip(sub_weights, shape_indices, sub_indices):
            if w == 0.0:
                continue
            index = self._blend_points[shape]
            targets = [(out, self._blend_offsets[sub])]
            if normal_sum is not None:
                targets.append((normal_sum, self._blend_normal_offsets[sub]))
            for target, offsets in targets:
                if len(index):  # sparse: offset k moves point index[k]
                    m = min(len(index), len(offsets))
                    keep = (index[:m] >= 0) & (index[:m] < len(target))
                    np.add.at(target, index[:m][keep], float(w) * offsets[:m][keep])
                elif len(offsets) == len(target):
                    target += float(w) * offsets
        return out, normal_sum

    def deform(self, points: np.ndarray, tc: Usd.TimeCode) -> Deformation:
        """The mesh's `points` (stage units, (N, 3)) skinned at `tc`."""
        warnings = list(self.setup_warnings)
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        n = len(points)
        normal_offsets = None
        if self._blend is not None:
            points, normal_offsets = self._apply_blend_shapes(points, tc)
        if not self.skinning_query.HasJointInfluences():
            # Blend shapes alone (a face rig bound to a skeleton only for its animation):
            # the points stay in the mesh's space, as UsdSkel.BakeSkinning leaves them, and
            # directions need no turning back to the rest pose.
            rest = np.zeros((n, 4))
            rest[:, 3] = 1.0
            return Deformation(points, np.broadcast_to(np.eye(3), (n, 3, 3)), rest,
                               warnings=warnings, normal_offsets=normal_offsets)
        xforms = _matrices(self.skel_query.ComputeSkinningTransforms(tc))
        bad_joints = ~np.isfinite(xforms).all(axis=(1, 2))
        if bad_joints.any():
            warnings.append(f"{self.skeleton_prim.GetPath()}: {int(bad_joints.sum())} joint "
                            f"transforms are NaN or infinite at time {tc.GetValue():g}; those "
                            f"joints hold their bind pose")
            xforms[bad_joints] = np.eye(4)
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
            return Deformation(points, np.broadcast_to(np.eye(3), (n, 3, 3)), None,
                               warnings=warnings, normal_offsets=normal_offsets)
        bad_weights = ~np.isfinite(weights)
        if bad_weights.any():
            warnings.append(f"{self.path}: {int(bad_weights.sum())} joint weights are NaN or "
                            f"infinite; ignored")
            weights = np.where(bad_weights, 0.0, weights)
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
        if not (np.isfinite(skel_world).all() and np.isfinite(mesh_world).all()):
            warnings.append(f"{self.path}: its or its skeleton's transform is NaN or infinite; "
                            f"drawn unskinned")
            return Deformation(points, np.broadcast_to(np.eye(3), (n, 3, 3)), None,
                               warnings=warnings, normal_offsets=normal_offsets)
        try:
            to_local = skel_world @ np.linalg.inv(mesh_world)
        except np.linalg.LinAlgError:
            to_local = skel_world @ np.linalg.pinv(mesh_world)
        # Row vectors: p_local = [p, 1] bind blend_n to_local.
        full = bind[None] @ blend @ to_local[None]
        skinned = np.einsum("ni,nij->nj", np.c_[points, np.ones(n)], full)[:, :3]
        linear = full[:, :3, :3]
        normal_matrices = cofactors(linear)  # the inverse transpose up to a positive factor
        # Column convention: deformed = A rest with A = linear^T; back to rest: R(A)^T.
        rest = rotation_quaternions(np.transpose(linear, (0, 2, 1)))
        rest[:, :3] *= -1.0  # the conjugate quaternion: the inverse rotation
        return Deformation(skinned, normal_matrices, rest, warnings=warnings,
                          normal_offsets=normal_offsets)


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
                    if target_prim.IsA(UsdGeom.Mesh) and (target.HasJointInfluences()
                                                          or target.HasBlendShapes()):
                        self._targets[str(target_prim.GetPath())] = SkinnedMesh(
                            target_prim, query, target)

    def get(self, prim: Usd.Prim) -> SkinnedMesh | None:
        return self._targets.get(str(prim.GetPath()))

    def __len__(self) -> int:
        return len(self._targets)
