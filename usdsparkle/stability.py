"""Run the stiff and extreme cases on both backends and judge them.

For each case of `stiff_cases.STIFF_CASES`: the GL renderer's beauty and sparkle AOVs, and the
float64 reference's sparkle AOV at the same sample positions. A case passes when no output
holds a NaN or an Inf, the sparkle stays under the model's analytic bound, and (where the case
is well-defined in float32) GL agrees with the reference within the case's tolerance: pixel
by pixel, or in the mean where each pixel's answer is float32 noise by design.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from .core.metrics import (mean_difference_z, onoff_disagreement, relative_l1,
                      relative_mean_difference)
from .core.params import SparkleParams, sparkle_bound as flake_bound
from .gl_reference import reference_sparkle
from .reference.image import effective_params, sample_geometry
from .core import methods
from .reference.glints import glint_bound
from .reference.ward import NV_MIN  # Ward's alpha uses max(N.V, NV_MIN), as the shader
from .core.lights import light_irradiance
from .scene.types import Scene
from .stiff_cases import STIFF_CASES, StiffCase

# A statistics case passes while its means differ by at most this many standard errors.
Z_LIMIT = 4.0


@dataclass
class CaseResult:
    name: str
    nan_count: int
    inf_count: int
    max_value: float
    max_rel_error: float  # relative L1 of the images, or of their means (case.compare)
    bound: float
    onoff_disagreement: float | None
    passed: bool
    why: str = ""
    quality: str = "paper"  # the multigrid quality mode the case ran with
    method: str = methods.PAPER.name  # the sparkle method the case ran with (docs/methods.md)
    reached: dict = field(default_factory=dict)  # reached_extremes of the case's samples
    lit_pixels: int = 0  # pixels where the GL sparkle is > 0
    lit_pixels_reference: int = 0  # pixels where the reference's sparkle is > 0

    def as_json(self) -> dict:
        return asdict(self)


def _sparkle_samples(scene: Scene, visibility: dict[str, np.ndarray]):
    """(index, item, sparkle params, sample geometry) of each item with sparkle and samples."""
    for index, item in enumerate(scene.meshes):
        params = effective_params(scene, item, None)
        geo = sample_geometry(scene, visibility, index) if params is not None else None
        if geo is not None:
            yield index, item, params, geo


def sparkle_bound(scene: Scene, visibility: dict[str, np.ndarray], width: int | None = None,
                  height: int | None = None) -> float:
    """An upper bound of the sparkle radiance over the scene's samples: the glint term's
    (glint_bound, by the method's record) plus max flake sum x max Ward term x the largest
    summed irradiance any sample receives."""
    bound = 0.0
    for index, item, params, geo in _sparkle_samples(scene, visibility):
        method = methods.get(params.method)
        glint = 0.0
        if method.glint:
            h, w = visibility["item"].shape
            world = item.world_from_instances()
            for k in np.unique(geo.instance):  # the footprint uses the output pixel size
                sel = geo.instance == k
                glint = max(glint, glint_bound(params, scene.camera, width or w, height or h,
                                               world[k], geo.P[sel], geo.N[sel], scene.lights))
            bound = max(bound, glint)
            if not method.multigrid:
                continue
        flakes = flake_bound(params)  # peak x instances x seeds x (1 + cv) x color x intensity
        if method.wang_view and params.wang_lighting == "unlit":
            bound = max(bound, flakes)
            continue
        ward_max = (np.sqrt(params.specular / NV_MIN)
                    / (4 * np.pi * params.alphas[0] * params.alphas[1]))
        irradiance = sum(light_irradiance(light, geo.P, N=geo.N)[0].max(axis=-1)
                         for light in scene.lights) if scene.lights else np.zeros(1)
        bound = max(bound, glint + flakes * ward_max * float(np.max(irradiance)))
    return bound


def reached_extremes(scene: Scene, visibility: dict[str, np.ndarray]) -> dict[str, float]:
    """The extremes the sparkle samples of a frame actually reach, in float64 at the
    reference's sample points (the GL samples see the same points):
    min_nv (N.V), min_nl (N.L over lit samples and lights), min_tt (t.t of eq 8,
    t = Vdir - (Vdir.N) N), min_dist / max_dist (camera distance, metres), min_origin_dist
    (|P|), min_tangent_ratio (|T - (T.N) N| / |T|, 0 for a zero T), min/max_tangent_length,
    min_normal_length (of the interpolated normal, before its guard), min_lobe_z (the half
    vector's distance from N in roughness units, sqrt((H.T / a_x)^2 + (H.B / a_y)^2), over
    lit samples and lights: <= 1 where the lobe's core is seen), min_roughness, max_tau and
    max_jitter (the smaller of jitter and noise density; of the sparkle params), samples (their number), zero_area_triangles (of the drawn meshes) and
    samples_beside_zero_area (samples on a triangle sharing a vertex with one). Empty when no
    sample sees a sparkle surface."""
    from .reference.ward import tangent_frame
    C = np.asarray(scene.camera.position, np.float64)
    parts: dict[str, list[float]] = {}

    def note(name, values):
        values = np.asarray(values, np.float64)
        if values.size:
            parts.setdefault(name, []).append(float(
                values.min() if name.startswith("min") else values.max()
                if name.startswith("max") else values.sum()))
    for index, item, params, geo in _sparkle_samples(scene, visibility):
        note("samples", [len(geo.P)])
        note("min_normal_length", geo.normal_length)
        tris = np.asarray(item.indices, np.int64).reshape(-1, 3)
        corners = np.asarray(item.positions, np.float64)[tris]
        area2 = np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0],
                                        corners[:, 2] - corners[:, 0]), axis=-1)
        flat = area2 == 0.0
        note("zero_area_triangles", [int(flat.sum())])
        beside = np.isin(tris, np.unique(tris[flat])).any(axis=1) & ~flat
        note("samples_beside_zero_area", [int(beside[geo.triangle].sum())])
        rel = geo.P - C
        dist = np.linalg.norm(rel, axis=-1)
        vdir = rel / np.maximum(dist, 1e-300)[:, None]
        n = geo.N
        has_n = np.linalg.norm(n, axis=-1) > 0
        vn = np.einsum("ij,ij->i", vdir, n)
        t = vdir - vn[:, None] * n
        note("min_nv", -vn[has_n])
        note("min_tt", np.einsum("ij,ij->i", t, t)[has_n])
        fn, ft, fb = tangent_frame(n, geo.T)
        ax, ay = params.alphas
        for light in scene.lights:
            _, L = light_irradiance(light, geo.P, N=n, V=-vdir)
            nl = np.einsum("ij,ij->i", L, n)
            lit = has_n & (nl > 0) & (vn < 0)
            note("min_nl", nl[has_n & (nl > 0)])
            H = L - vdir
            H /= np.maximum(np.linalg.norm(H, axis=-1), 1e-300)[:, None]
            z = np.hypot(np.einsum("ij,ij->i", H, ft) / ax, np.einsum("ij,ij->i", H, fb) / ay)
            note("min_lobe_z", z[lit])
        note("min_dist", dist)
        note("max_dist", dist)
        note("min_origin_dist", np.linalg.norm(geo.P, axis=-1))
        t_len = np.linalg.norm(geo.T, axis=-1)
        t_perp = geo.T - np.einsum("ij,ij->i", geo.T, n)[:, None] * n
        ratio = np.divide(np.linalg.norm(t_perp, axis=-1), t_len, out=np.zeros_like(t_len),
                          where=t_len > 0)
        note("min_tangent_ratio", ratio[has_n])
        note("min_tangent_length", t_len)
        note("max_tangent_length", t_len)
        note("min_roughness", [min(params.roughness_x, params.roughness_y)])
        note("max_tau", [params.tau])
        note("max_jitter", [min(params.jitter, params.noise_density)])
    return {k: (min(v) if k.startswith("min") else max(v) if k.startswith("max") else sum(v))
            for k, v in sorted(parts.items())}


# A case expected to be black (StiffCase.expected_lit) must expect fewer lit evaluations
# than this over its samples.
BLACK_EXPECTED_MAX = 1e-3


def lit_problems(case: StiffCase, params: SparkleParams, reached: dict, lit_gl: int,
                 lit_ref: int) -> list[str]:
    """Why the case's images are not lit (or black) where they should be (empty when they are)."""
    expected = case.expected_lit(params, reached) if case.expected_lit is not None else None
    if expected is None:
        if lit_gl == 0 or lit_ref == 0:
            return [f"draws no sparkle (GL {lit_gl}, reference {lit_ref} lit pixels): "
                    "a black image tests nothing"]
        return []
    if expected >= BLACK_EXPECTED_MAX:
        return [f"meant to be black but expects {expected:.3g} lit flake evaluations"]
    if lit_gl or lit_ref:
        return [f"expected black ({expected:.2g} lit flake evaluations expected), but GL lights "
                f"{lit_gl} and the reference {lit_ref} pixels"]
    return []


def regime_problems(case: StiffCase, reached: dict[str, float]) -> list[str]:
    """Why the case did not reach its named regime (empty when it did)."""
    problems = []
    for name, op, limit in case.regime:
        value = reached.get(name)
        ok = value is not None and (value <= limit if op == "<=" else value >= limit)
        if not ok:
            problems.append(f"did not reach its regime: {name} "
                            f"{'unreached' if value is None else f'{value:.3g}'} "
                            f"(needs {op} {limit:g})")
    return problems


def run_case(case: StiffCase, params: SparkleParams, renderer, width: int, height: int
             ) -> CaseResult:
    """Render one case on both backends and judge it."""
    from .render.visibility import render_visibility
    scene = case.scene(params, width, height)
    images = renderer.render(scene, aovs=("beauty", "sparkle"))
    visibility = render_visibility(scene, width, height, renderer.ssaa)
    ref = reference_sparkle(scene, width, height, renderer.ssaa, visibility=visibility)
    outputs = [images["beauty"], images["sparkle"], ref]
    nan_count = int(sum(np.isnan(o).sum() for o in outputs))
    inf_count = int(sum(np.isinf(o).sum() for o in outputs))
    finite = [o[np.isfinite(o)] for o in outputs[1:]]
    max_value = float(max((f.max() for f in finite if f.size), default=0.0))
    bound = sparkle_bound(scene, visibility, width, height)
    reached = reached_extremes(scene, visibility)
    problems = regime_problems(case, reached)
    lit_gl = int(np.count_nonzero((images["sparkle"] > 0).any(axis=-1)))  # NaNs: counted above
    lit_ref = int(np.count_nonzero((ref > 0).any(axis=-1)))
    sparkle = next((m.sparkle for m in scene.materials.values() if m.sparkle is not None), params)
    problems += lit_problems(case, sparkle, reached, lit_gl, lit_ref)
    if nan_count or inf_count:
        problems.append(f"{nan_count} NaN, {inf_count} Inf")
    if max_value > bound * (1 + 1e-3) + 1e-12:
        problems.append(f"max {max_value:.4g} above the analytic bound {bound:.4g}")
    rel, onoff = float("nan"), None
    if not nan_count and not inf_count:
        onoff = onoff_disagreement(images["sparkle"], ref)
        if case.compare == "statistics":
            rel = relative_mean_difference(images["sparkle"], ref)
            z = mean_difference_z(images["sparkle"], ref)
            if z > Z_LIMIT:
                problems.append(f"GL vs reference means differ by {rel:.4f} (relative), "
                                f"{z:.1f} standard errors > {Z_LIMIT}")
        else:
            rel = relative_l1(images["sparkle"], ref)
            if rel > case.tolerance:
                problems.append(f"GL vs reference relative L1 {rel:.4f} > {case.tolerance}")
    return CaseResult(case.name, nan_count, inf_count, max_value, rel, bound, onoff,
                      passed=not problems, why="; ".join(problems), reached=reached,
                      lit_pixels=lit_gl, lit_pixels_reference=lit_ref)


def run_all(params: SparkleParams, width: int = 96, height: int = 64,
            cases: tuple[StiffCase, ...] = STIFF_CASES,
            qualities: tuple[str, ...] | None = None,
            methods: tuple[str, ...] | None = None) -> list[CaseResult]:
    """Every case for `params` at a small resolution (one shared renderer); with
    `qualities` (e.g. params.QUALITIES) every case once per quality mode, in that order; with
    `methods` (e.g. params.METHODS) all of that once per sparkle method."""
    from .render.renderer import Renderer
    renderer = Renderer(width, height)
    results = []
    for method in methods or (params.method,):
        for quality in qualities or (params.quality,):
            run = params.replace(quality=quality, method=method)
            for case in cases:
                result = run_case(case, run, renderer, width, height)
                result.quality = quality
                result.method = method
                results.append(result)
    return results
