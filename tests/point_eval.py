"""Point evaluation: the sparkle at chosen (P, N, V, L, T) through the GLSL shader files and
through the float64 reference, to compare them where no rendered image reaches (N.V = 1e-6,
t.t = 1e-14, tangents of length 1e-3 or 1e3, roughness 1e-6).

Each point is one draw of `shaders/point_eval.frag.glsl` into one texel of a float target,
with the program of the material's own variant (the renderer's VariantKey, defines and
uniform writes) plus one delta light of unit irradiance from L. The camera is at
C = P + dist V looking at P (its pixel axes give the glint methods' footprint, as in a
width x height render). The reference evaluates the same point with a distant light of
radiance 1 and angle 0 (E = 1 exactly), from the inputs as the shader receives them (rounded
to float32): a difference the float32 vectors cannot hold (two unit vectors 5e-9 apart in
their components) is no disagreement of the two backends.
"""
from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np

from usdsparkle.core import methods
from usdsparkle.core.params import SparkleParams
from usdsparkle.render.renderer import (DICTIONARY_UNIT, NOISE_UNIT, Renderer,
                                        UnwrittenUniformError, _write, _written,
                                        sparkle_variant_fields, unwritten_uniforms)
from usdsparkle.render.variants import VariantKey, compile_program
from usdsparkle.scene.types import (CameraData, LightData, MaterialData, MeshItem, Scene,
                                    look_at)


def _f32(v) -> tuple:
    return tuple(float(x) for x in np.asarray(v, np.float32))


@dataclass(frozen=True)
class EvalPoint:
    """One chosen shading configuration (world = object space); vectors need not be unit
    except N, V and L."""

    label: str
    N: tuple
    V: tuple
    L: tuple
    T: tuple
    P: tuple = (0.0, 0.0, 0.0)
    dist: float = 2.0

    @property
    def camera(self) -> np.ndarray:
        return np.asarray(self.P, np.float64) + self.dist * np.asarray(self.V, np.float64)

    def as_float32(self) -> "EvalPoint":
        """The point with its vectors rounded to float32, as the shader's uniforms hold them."""
        return EvalPoint(self.label, _f32(self.N), _f32(self.V), _f32(self.L), _f32(self.T),
                         _f32(self.P), self.dist)


def _camera(point: EvalPoint) -> CameraData:
    P = np.asarray(point.P, np.float64)
    up = (0.0, 1.0, 0.0) if abs(point.V[1]) < 0.9 else (1.0, 0.0, 0.0)
    return CameraData(prim_path="/PointEval", camera_to_world=look_at(point.camera, P, up))


def _light(point: EvalPoint) -> LightData:
    d = -np.asarray(point.L, np.float64)
    return LightData(prim_path="/PointEvalLight", kind="distant", radiance=(1.0, 1.0, 1.0),
                     direction=tuple(d), angle=0.0)


class PointEvaluator:
    """GLSL evaluations of chosen points for one material (a Renderer supplies the context,
    the uniform writes and the textures)."""

    def __init__(self, width: int = 96, height: int = 64, search_dir=None):
        self.width, self.height = width, height
        self.renderer = Renderer(width, height)
        self.ctx = self.renderer.ctx
        self.search_dir = search_dir
        self._programs: dict[VariantKey, moderngl.Program] = {}
        self._targets = [self.ctx.texture((1, 1), 4, dtype="f4") for _ in range(2)]
        self._fbo = self.ctx.framebuffer(color_attachments=self._targets)
        self._vao = None

    def _key(self, params: SparkleParams) -> VariantKey:
        return VariantKey(lights=(0, 1, 0, 0, 0), **sparkle_variant_fields(params, params.method))

    def _program(self, key: VariantKey) -> moderngl.Program:
        if key not in self._programs:
            self._programs[key] = compile_program(self.ctx, "point_eval.vert.glsl",
                                                  "point_eval.frag.glsl", key.defines(),
                                                  search_dir=self.search_dir).program
        return self._programs[key]

    def evaluate(self, params: SparkleParams, points: list[EvalPoint]
                 ) -> tuple[np.ndarray, np.ndarray]:
        """(radiance (n, 3), terms (n, 4): Ward s and I_total rgb) of each point in float32."""
        key = self._key(params)
        program = self._program(key)
        vao = self.ctx.vertex_array(program, [])
        radiance = np.zeros((len(points), 3))
        terms = np.zeros((len(points), 4))
        for i, point in enumerate(points):
            point = point.as_float32()
            camera = _camera(point)
            _written[program.glo] = set()
            frame = {"proj": np.eye(4), "view": np.eye(3), "camera": camera}
            self.renderer._set_frame_uniforms(program, frame)
            self.renderer._set_sparkle_uniforms(program, params, key)
            rel = np.asarray(point.P, np.float64) - point.camera
            for name, value in (("u_peP", point.P), ("u_peRel", rel), ("u_peN", point.N),
                                ("u_peV", point.V), ("u_peL", point.L), ("u_peT", point.T)):
                _write(program, name, value)
            _write(program, "u_peOrtho", 0, "i4")
            _written[program.glo].update(("u_noiseTexture", "u_chDictionary"))
            if program.get("u_noiseTexture", None) is not None:
                self.renderer._noise().use(NOISE_UNIT)
                program["u_noiseTexture"].value = NOISE_UNIT
            if program.get("u_chDictionary", None) is not None:
                self.renderer._dictionary().use(DICTIONARY_UNIT)
                program["u_chDictionary"].value = DICTIONARY_UNIT
            missing = unwritten_uniforms(program)
            if missing:
                raise UnwrittenUniformError(f"point_eval ({key.label()}): uniform(s) "
                                            f"{', '.join(missing)} never written")
            self._fbo.use()
            self._fbo.viewport = (0, 0, 1, 1)
            self._fbo.clear(0.0, 0.0, 0.0, 0.0)
            vao.render(moderngl.TRIANGLES, vertices=3)
            radiance[i] = np.frombuffer(self._targets[0].read(), np.float32)[:3]
            terms[i] = np.frombuffer(self._targets[1].read(), np.float32)
        vao.release()
        return radiance, terms


def reference_points(params: SparkleParams, point: EvalPoint, P: np.ndarray, N: np.ndarray,
                     T: np.ndarray, width: int = 96, height: int = 64
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(radiance (k, 3), terms (k, 4): Ward s and I_total rgb) in float64 at k variants
    (P, N, T rows) of `point`, seen from its camera and lit by its light."""
    from usdsparkle.reference.image import effective_params
    from usdsparkle.reference.radiance import sparkle_radiance
    from usdsparkle.reference.sparkle import sparkle_intensity
    from usdsparkle.reference.ward import ward
    C = point.camera
    light = _light(point)
    material = MaterialData(path="/M", inputs={}, sparkle=params)
    item = MeshItem(prim_path="/P", positions=np.zeros((3, 3)), normals=np.zeros((3, 3)),
                    tangents=np.zeros((3, 3)), indices=np.zeros(3, np.uint32),
                    local_to_world=np.eye(4), material_path="/M")
    scene = Scene(source="<point>", time=0.0, meters_per_unit=1.0, up_axis="Y",
                  camera=_camera(point), meshes=[item], materials={"/M": material}, lights=[light])
    run = effective_params(scene, item, None)
    terms = np.zeros((len(P), 4))
    method = methods.get(run.method)
    if method.glint:
        from usdsparkle.reference.glints import glint_radiance
        radiance = glint_radiance(scene.camera, width, height, np.eye(4), P, N, T, [light], run)
    else:
        radiance = sparkle_radiance(P, C, N, T, [light], run)
    if method.multigrid:
        grid = run.replace(method=methods.PAPER.name, quality="paper") if method.glint else run
        V = C - P
        V /= np.linalg.norm(V, axis=-1, keepdims=True)
        terms[:, 0] = ward(N, T, np.broadcast_to(np.asarray(point.L, np.float64), P.shape), V,
                           grid)
        terms[:, 1:] = sparkle_intensity(P, np.broadcast_to(C, P.shape), N, grid,
                                         return_rgb=True)
    return radiance, terms


def _unit(v) -> tuple:
    v = np.asarray(v, np.float64)
    return tuple(v / np.linalg.norm(v))


def _frame(n) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A unit normal and two unit tangents orthogonal to it (float64)."""
    n = np.asarray(_unit(n))
    a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    t = a - a.dot(n) * n
    t /= np.linalg.norm(t)
    return n, t, np.cross(n, t)


def _at(n, t, b, cos_n, azimuth) -> tuple:
    """The unit vector at cosine `cos_n` to n, at `azimuth` (radians) from t towards b."""
    sin_n = np.sqrt(max(0.0, 1.0 - cos_n * cos_n))
    return _unit(cos_n * n + sin_n * (np.cos(azimuth) * t + np.sin(azimuth) * b))


# The extremes of the guards (docs/model.md, "Guards").
GRAZING_COSINES = (1e-6, 1e-4, 1e-2)
TANGENT_LENGTHS = (1e-3, 1.0, 1e3)


def extreme_points() -> list[EvalPoint]:
    """The chosen points: N.V and N.L in {1e-6, 1e-4, 1e-2} (and 0.6) around two normals;
    V within sqrt(t.t) = 1e-7 .. 1e-5 of N (t.t down to 1e-14); tangents of length 1e-3, 1
    and 1e3 that lean 1e-4 (usable) or 1e-8 (degenerate) of their length off N; the mirror
    configuration H = N (where roughness 1e-6 leaves a finite peak)."""
    points = []
    normals = ((0.0, 1.0, 0.0), (0.3, 0.9, 0.2))
    for k, normal in enumerate(normals):
        n, t, b = _frame(normal)
        T = tuple(t)
        for nv in GRAZING_COSINES + (0.6,):
            for nl in GRAZING_COSINES + (0.6,):
                V = _at(n, t, b, nv, 0.3)
                for name, az in (("mirror", 0.3 + np.pi), ("side", 0.3 + 2.0)):
                    points.append(EvalPoint(f"n{k} nv={nv:g} nl={nl:g} {name}", tuple(n), V,
                                            _at(n, t, b, nl, az), T))
        for tilt in (1e-7, 1e-6, 1e-5):  # t.t = 1e-14, 1e-12, 1e-10
            V = _unit(n + tilt * t)
            for nl, name in ((1.0, "L=N"), (0.6, "L off N")):
                for j in range(8):  # 8 places on the surface: some of them meet a flake
                    points.append(EvalPoint(f"n{k} tt={tilt * tilt:g} {name} P{j}", tuple(n), V,
                                            _at(n, t, b, nl, 2.5), T))
        for length in TANGENT_LENGTHS:
            for lean in (1e-4, 1e-8):
                T_lean = tuple(length * (np.sqrt(1.0 - lean * lean) * n + lean * b))
                V = _at(n, t, b, 0.7, 0.4)
                points.append(EvalPoint(f"n{k} |T|={length:g} lean={lean:g}", tuple(n), V,
                                        _at(n, t, b, 0.5, 0.4 + np.pi), T_lean))
        V = _at(n, t, b, 0.8, 1.1)
        mirror = tuple(2.0 * np.dot(n, V) * n - np.asarray(V))
        points.append(EvalPoint(f"n{k} H=N", tuple(n), V, mirror, T))
        points.append(EvalPoint(f"n{k} H=N far", tuple(n), V, mirror, T, dist=40.0))
    # Each point at its own place on the surface (its tangent plane), so that the points meet
    # independent flakes and grid cells.
    for i, point in enumerate(points):
        n, t, b = _frame(point.N)
        P = tuple(float(x) for x in (0.0131 * i) * t + (0.0077 * i) * b)
        points[i] = EvalPoint(point.label, point.N, point.V, point.L, point.T, P, point.dist)
    return points


# float32's unit roundoff: the size of an input's rounding, and of each rounding step after it.
EPS32 = 2.0 ** -24
# Random input perturbations the reference is evaluated at to measure the point's sensitivity.
PERTURBATIONS = 6
PERTURB_ULPS = 4.0


def lobe_widths(params: SparkleParams) -> tuple[float, float | None]:
    """(smooth, random) widths in slope space (tan of the half vector's angle to N) of
    `params.method`: the smooth lobe and the scale of the random glint pattern in slope, from
    its record's `lobes` (e.g. GGX's alpha and the microfacet lattice r_m for deliot2023);
    Ward's roughness and None for the multi-grid family, whose record names none."""
    lobes = methods.get(params.method).lobes
    if lobes is not None:
        return methods.resolve(lobes)(params)
    return min(params.alphas), None  # SparkleParams.alphas: roughness at least ROUGHNESS_MIN


def resolvable(params: SparkleParams, point: EvalPoint) -> bool:
    """Whether float32 can resolve the lobe at this point. The half vector H = (L + V) / |L + V|
    carries an error of about delta = 2 EPS32 / |L + V| from the rounding of L and V. A smooth
    lobe exp(-h^2 / w^2) changes its exponent by (2 h delta + delta^2) / w^2 at slope h, which
    must stay <= 0.05 (so roughness 1e-6 is resolvable near the mirror direction only); a
    random glint pattern of slope scale w needs delta <= 0.02 w. Elsewhere (roughness 1e-6
    away from the mirror direction, any lobe at N.V = N.L = 1e-6) the float32 answer is noise
    by design: finite and bounded, not comparable."""
    n = np.asarray(point.N, np.float64)
    half = np.asarray(point.L, np.float64) + np.asarray(point.V, np.float64)
    length = float(np.linalg.norm(half))
    if length == 0.0:
        return False
    delta = 2.0 * EPS32 / length
    smooth, random = lobe_widths(params)
    if random is not None and delta > 0.02 * random:
        return False
    h = half / length
    hz = float(h @ n)
    slope = float(np.linalg.norm(h - hz * n)) / max(hz, 1e-300)
    return (2.0 * slope * delta + delta * delta) / (smooth * smooth) <= 0.05


@dataclass
class PointComparison:
    """GL against the reference at each point (arrays over the points)."""

    points: list[EvalPoint]
    gl: np.ndarray            # (n, 3) float32 radiance
    ref: np.ndarray           # (n, 3) float64 radiance at the float32 inputs
    resolvable: np.ndarray    # (n,) bool
    agree: np.ndarray         # (n,) bool: GL radiance within the tolerance of the reference's range
    ward_agree: np.ndarray    # (n,) bool: the same for Ward's s alone

    @property
    def finite(self) -> bool:
        return bool(np.all(np.isfinite(self.gl)) and np.all(np.isfinite(self.ref)))

    def disagreeing(self) -> list[str]:
        """Labels of resolvable points where GL's radiance is outside the reference's range."""
        return [p.label for p, r, a in zip(self.points, self.resolvable, self.agree)
                if r and not a]

    def ward_disagreeing(self) -> list[str]:
        """Labels of resolvable points where GL's Ward s is outside the reference's range."""
        return [p.label for p, r, a in zip(self.points, self.resolvable, self.ward_agree)
                if r and not a]

    def lit(self) -> int:
        """Resolvable points where the reference is not black."""
        return int(np.sum(self.resolvable & (np.abs(self.ref).max(axis=-1) > 0)))


def _perturbed(point: EvalPoint, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    """(P, N, T) arrays of the point and PERTURBATIONS copies moved by a few float32 ulps
    (P by ulps of the camera distance, so V moves by as much)."""
    k = PERTURBATIONS
    step = PERTURB_ULPS * EPS32
    P = np.asarray(point.P, np.float64) + np.concatenate(
        [np.zeros((1, 3)), step * point.dist * rng.standard_normal((k, 3))])
    N = np.asarray(point.N, np.float64) + np.concatenate(
        [np.zeros((1, 3)), step * rng.standard_normal((k, 3))])
    N /= np.linalg.norm(N, axis=-1, keepdims=True)
    T0 = np.asarray(point.T, np.float64)
    T = T0 + np.concatenate([np.zeros((1, 3)),
                             step * np.linalg.norm(T0) * rng.standard_normal((k, 3))])
    return P, N, T


def compare_points(evaluator: PointEvaluator, params: SparkleParams, points: list[EvalPoint],
                   rtol: float = 0.02, seed: int = 0) -> PointComparison:
    """Evaluate `points` on both backends. GL agrees at a point when it lies within
    `rtol` (relative to the largest reference value there, plus 1e-30) of the reference's
    range over the float32 inputs and PERTURBATIONS copies moved by PERTURB_ULPS ulps (the
    radiance, and Ward's s on its own): so a flake edge or an N.L of 1e-6 (whose float32 dot
    product carries a 6% error) is judged by what float32 inputs can hold. The default 2%
    leaves room for the shader's own float32 steps that input rounding does not model (the
    jitter multiplies the noise's error by p_n = 100); a formula difference (a missing clamp:
    10x at N.V = 1e-6, a wrong tangent frame: tens of percent) stays far outside it."""
    rng = np.random.default_rng(seed)
    gl, gl_terms = evaluator.evaluate(params, points)
    n = len(points)
    ref, lo, hi = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    ward_lo, ward_hi = np.zeros(n), np.zeros(n)
    for i, point in enumerate(points):
        values, terms = reference_points(params, point.as_float32(), *_perturbed(
            point.as_float32(), rng), evaluator.width, evaluator.height)
        ref[i], lo[i], hi[i] = values[0], values.min(axis=0), values.max(axis=0)
        ward_lo[i], ward_hi[i] = terms[:, 0].min(), terms[:, 0].max()
    scale = np.maximum(np.abs(hi).max(axis=-1), np.abs(lo).max(axis=-1))[:, None]
    slack = rtol * scale + 1e-30
    agree = np.all((gl >= lo - slack) & (gl <= hi + slack), axis=-1)
    ward_agree = (gl_terms[:, 0] >= ward_lo * (1 - rtol) - 1e-30) \
        & (gl_terms[:, 0] <= ward_hi * (1 + rtol) + 1e-30)
    ok = np.array([resolvable(params, p) for p in points])
    return PointComparison(points, gl, ref, ok, agree, ward_agree)
