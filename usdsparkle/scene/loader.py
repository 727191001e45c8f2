"""USD stage -> Scene: the one entry point the renderer and the CLI use.

`StageScene` opens and checks the stage once, walks it once (purposes, PointInstancer
prototypes, native instances through their prototypes) and keeps one geometry reader per
distinct prim, so `frame(time)` only reads what is time-varying: transforms, visibility,
points, lights, camera and material values.
"""
from __future__ import annotations

import dataclasses

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pxr import Sdf, Tf, Usd, UsdGeom, UsdShade, UsdUtils

from ..mtlx.compose import compose_mtlx_references
from .usd_diagnostics import usd_error_text, usd_warnings_captured
from .cameras import framing_camera, read_camera
from .errors import SceneError, WarningSink
from .geometry import UV_FALLBACK_NAMES, GprimReader, MeshReader
from .light_reach import draw_bounds
from .lights import default_camera_light, light_kind_of, read_light
from .materials import MaterialReader
from .skinning import SkelBindings
from .types import LightData, MaterialData, MeshItem, Scene
from .xforms import instance_transforms, instancer_problem, to_column

PURPOSES = ("default", "render", "proxy", "guide")
DEFAULT_PURPOSES = ("default", "proxy")  # usdrecord's default
_UNSUPPORTED_GPRIMS = ("Points", "BasisCurves", "NurbsCurves", "HermiteCurves", "NurbsPatch",
                       "TetMesh")
_MAX_INSTANCER_DEPTH = 8


@dataclass
class _Gprim:
    """A gprim to draw: its prim (maybe an instance proxy), shared reader, visibility chain
    (indices of the visibility attributes on it and its ancestors) and material per group."""

    prim: Usd.Prim
    reader: MeshReader | GprimReader
    visibility: tuple[int, ...]
    materials: list[str | None]


@dataclass
class _Prototype:
    root: Usd.Prim
    gprims: list[_Gprim] = field(default_factory=list)
    instancers: list["_Instancer"] = field(default_factory=list)


@dataclass
class _Instancer:
    prim: Usd.Prim
    visibility: tuple[int, ...]
    prototypes: list[_Prototype] = field(default_factory=list)


@dataclass
class _Light:
    prim: Usd.Prim
    visibility: tuple[int, ...]


class StageScene:
    """A USD stage prepared for rendering frame by frame.

    `stage_or_path`: a Usd.Stage or a file path. `purposes`: imageable purposes drawn besides
    "default" (usdrecord's default adds "proxy"). `camera`: a prim path (`/World/cam`) or a
    prim name (`main_cam`); None follows usdrecord: the camera named by the primary camera
    name (UsdUtils.GetPrimaryCameraName, `main_cam`) if there is one, else the framing camera
    (`framing_camera`), even when the stage has other cameras (a warning names them: pick one
    by name or path). A named camera that is not there is a SceneError. `load_payloads`: open with all
    payloads loaded (a given stage has them loaded too).
    """

    def __init__(self, stage_or_path, *, purposes=DEFAULT_PURPOSES, camera: str | None = None,
                 load_payloads: bool = True):
        self._sink = WarningSink()
        self._init_warnings: list[str] = []
        # USD prints its composition warnings to stderr itself: caught here, and said once
        # each in the loader's words (scene/usd_diagnostics.py).
        with usd_warnings_captured() as usd_said:
            self._stage, self.source = _open(stage_or_path, load_payloads)
            # .mtlx references: composed in memory through the session layer (usd-core has
            # no UsdMtlx); the arcs that failed for lack of a .mtlx file format are covered.
            self.mtlx = compose_mtlx_references(self._stage)
        for message in self.mtlx.warnings:  # each names its .mtlx file and line
            self._note(message, names_its_file=True)
        errors = [str(e) for e in self._stage.GetCompositionErrors()]
        for error in errors:
            if not self.mtlx.covers(error):
                self._note(f"composition error: {error}")
        for message in usd_said:
            if not self.mtlx.covers(message) and not _said_by(message, errors):
                self._note(f"USD: {message}")
        unknown = [p for p in purposes if p not in PURPOSES]
        if unknown:
            raise ValueError(f"unknown purposes {unknown}; choose from {', '.join(PURPOSES)}")
        self.purposes = tuple(dict.fromkeys(("default",) + tuple(purposes)))
        self.meters_per_unit = _meters_per_unit(self._stage, self.source)
        self.up_axis = str(UsdGeom.GetStageUpAxis(self._stage))
        self._materials = MaterialReader(self._stage, self.source)
        self._readers: dict[str, MeshReader | GprimReader] = {}
        self._visibility_attrs: list[Usd.Attribute] = []
        self._visibility_index: dict[str, int] = {}
        self._gprims: list[_Gprim] = []
        self._instancers: list[_Instancer] = []
        self._lights: list[_Light] = []
        self._light_reads: dict[str, tuple] = {}
        self._light_listener = None
        self._skel = SkelBindings(self._stage)
        self._walk()
        self._bind_materials()
        self._camera_prim = self._pick_camera(camera)

    # -- public -------------------------------------------------------------------------
    @property
    def stage(self) -> Usd.Stage:
        return self._stage

    @property
    def frame_range(self) -> tuple[float, float]:
        return (float(self._stage.GetStartTimeCode()), float(self._stage.GetEndTimeCode()))

    @property
    def time_codes_per_second(self) -> float:
        return float(self._stage.GetTimeCodesPerSecond())

    @property
    def warnings(self) -> list[str]:
        """Every warning so far (opening and all frames read), without repeats."""
        return self._sink.messages

    @property
    def camera_path(self) -> str | None:
        """The camera prim used (None: the framing camera)."""
        return None if self._camera_prim is None else str(self._camera_prim.GetPath())

    def frame(self, time: float | None = None, errors: list[SceneError] | None = None, *,
              aspect: float | None = None) -> Scene:
        """The scene at time code `time` (None: the stage's start time code).

        `aspect`: the image's width / height (times the pixel aspect) when known; the framing
        camera (no camera on the stage) then fits the box to both of the image's half-angles,
        so a portrait image does not cut it (see `framing_camera`).

        Raises SceneError for a value no image can be made from (a camera, sparkle values).
        With an `errors` list, those errors are appended to it instead and the frame is still
        built (the framing camera, the material left out), so a validator sees everything
        the frame would drop as well."""
        t = self.frame_range[0] if time is None else float(time)
        tc = Usd.TimeCode(t)
        warnings: list[str] = list(self._init_warnings)
        xf = UsdGeom.XformCache(tc)
        mpu = self.meters_per_unit
        invisible = self._invisible(tc)

        def world(prim: Usd.Prim) -> np.ndarray:
            return to_column(xf.GetLocalToWorldTransform(prim), mpu)

        def shown(chain) -> bool:
            return not any(i in invisible for i in chain)

        material_cache: dict[str, tuple[MaterialData | None, tuple[str, ...]]] = {}
        material_errors: list[SceneError] = []

        def material(path: str | None):
            if path is None:
                return None, ()
            if path not in material_cache:
                try:
                    data, uvs, more = self._materials.read(self._stage.GetPrimAtPath(path), tc)
                except SceneError as exc:  # every invalid material of the frame is reported
                    material_errors.append(exc)
                    data, uvs, more = None, (), []
                warnings.extend(more)
                material_cache[path] = (data, uvs)
            return material_cache[path]

        meshes: list[MeshItem] = []

        def emit(g: _Gprim, local_to_world: np.ndarray, instances: np.ndarray | None = None):
            mats = [material(p) for p in g.materials]
            requested = tuple(dict.fromkeys(n for _, uvs in mats for n in uvs))
            primvars = tuple(dict.fromkeys(n for data, _ in mats if data is not None
                                           for n in data.primvar_inputs.values()))
            surfaces, more = g.reader.surfaces(tc, requested, primvars)
            warnings.extend(more)
            for s in surfaces:
                data, uvs = mats[s.group] if s.group < len(mats) else (None, ())
                uv_set = next((n for n in (*uvs, *UV_FALLBACK_NAMES, *s.uvs) if n in s.uvs),
                              None)
                meshes.append(MeshItem(
                    prim_path=str(g.prim.GetPath()), positions=s.positions, normals=s.normals,
                    tangents=s.tangents, indices=s.indices, local_to_world=local_to_world,
                    material_path=None if data is None else data.path,
                    uvs=s.uvs.get(uv_set) if uv_set else None, colors=s.colors,
                    double_sided=g.reader.double_sided, instance_transforms=instances,
                    uv_set=uv_set, primvars=_primvars_of(s.primvars, data),
                    deforming=g.reader.deforming, rest_positions=s.rest_positions,
                    rest_rotations=s.rest_rotations))
                warnings.extend(_primvar_input_problems(str(g.prim.GetPath()), s.primvars,
                                                        data))

        for g in self._gprims:
            if shown(g.visibility):
                emit(g, world(g.prim))
        for inst in self._instancers:
            if not shown(inst.visibility):
                continue
            for g, transforms in self._instanced(inst, tc, world, shown, 0, warnings):
                if len(transforms):
                    emit(g, world(inst.prim), transforms)

        if material_errors and errors is not None:
            errors.extend(material_errors)
        elif material_errors:
            first = material_errors[0]
            rest = "".join(f"; {e.located}" for e in material_errors[1:])
            raise SceneError(first.reason + rest, file=first.file, prim=first.prim,
                             attribute=first.attribute)
        materials = {}
        for path, (data, _) in material_cache.items():
            if data is not None and any(m.material_path == path for m in meshes):
                materials[path] = data

        lights: list[LightData] = []
        for light in self._lights:
            if shown(light.visibility):
                data, more = self._light(light.prim, world(light.prim), tc)
                warnings.extend(more)
                if data is not None:
                    lights.append(data)
        lights = _one_textured_dome(lights, warnings)

        lo, hi = _bounds(meshes)
        if self._camera_prim is not None:
            try:
                camera = read_camera(self._camera_prim, world(self._camera_prim), tc, mpu)
            except SceneError as exc:
                if errors is None:
                    raise exc.with_file(self.source) from None
                errors.append(exc.with_file(self.source))
                camera = framing_camera(lo, hi, self.up_axis, aspect)
        else:
            camera = framing_camera(lo, hi, self.up_axis, aspect)
        if not lights:
            lights.append(default_camera_light(camera.camera_to_world))
        self._sink.extend(warnings, self.source, t)
        return Scene(source=self.source, time=t, meters_per_unit=mpu, up_axis=self.up_axis,
                     camera=camera, meshes=meshes, materials=materials, lights=lights,
                     bounds_min=tuple(float(c) for c in lo),
                     bounds_max=tuple(float(c) for c in hi),
                     warnings=list(dict.fromkeys(warnings)))

    def _light(self, prim: Usd.Prim, local_to_world: np.ndarray, tc: Usd.TimeCode):
        """read_light, read again for a light without time samples only where it moved (any
        stage edit forgets what was read): an animation pays for what moves or changes."""
        if self._light_listener is None:
            self._light_listener = Tf.Notice.Register(
                Usd.Notice.ObjectsChanged, lambda *_: self._light_reads.clear(), self._stage)
        path, place = str(prim.GetPath()), local_to_world.tobytes()
        if path not in self._light_reads:
            varies = any(a.ValueMightBeTimeVarying() for a in prim.GetAttributes())
            self._light_reads[path] = (varies, None, None, ())
        varies, last_place, data, more = self._light_reads[path]
        if varies or last_place != place:
            data, more = read_light(prim, local_to_world, tc, self.meters_per_unit)
            self._light_reads[path] = (varies, place, data, tuple(more))
        return data, list(more)

    # -- opening ------------------------------------------------------------------------
    def _note(self, message: str, names_its_file: bool = False) -> None:
        self._init_warnings.append(message)
        self._sink.warn(message, None if names_its_file else self.source)

    def _visibility_chain(self, prim: Usd.Prim, root: Usd.Prim | None,
                          memo: dict[str, tuple[int, ...]]) -> tuple[int, ...]:
        """Indices of authored visibility attributes on `prim` and its ancestors (up to and
        including `root`, or the pseudo-root)."""
        key = str(prim.GetPath())
        if key in memo:
            return memo[key]
        own: tuple[int, ...] = ()
        if prim.IsA(UsdGeom.Imageable):
            attr = UsdGeom.Imageable(prim).GetVisibilityAttr()
            if attr.HasAuthoredValue():
                own = (self._visibility_attr_index(attr),)
        parent = prim.GetParent()
        up: tuple[int, ...] = ()
        if (root is None or prim != root) and parent and not parent.IsPseudoRoot():
            up = self._visibility_chain(parent, root, memo)
        memo[key] = up + own
        return memo[key]

    def _visibility_attr_index(self, attr: Usd.Attribute) -> int:
        key = str(attr.GetPath())
        if key not in self._visibility_index:
            self._visibility_index[key] = len(self._visibility_attrs)
            self._visibility_attrs.append(attr)
        return self._visibility_index[key]

    def _invisible(self, tc: Usd.TimeCode) -> set[int]:
        return {i for i, attr in enumerate(self._visibility_attrs)
                if attr.Get(tc) == UsdGeom.Tokens.invisible}

    def _reader(self, prim: Usd.Prim) -> MeshReader | GprimReader:
        source = prim.GetPrimInPrototype() if prim.IsInstanceProxy() else prim
        key = str(source.GetPath())
        reader = self._readers.get(key)
        if reader is None:
            if source.IsA(UsdGeom.Mesh):
                reader = MeshReader(source, self.meters_per_unit, self._skel.get(source))
            else:
                reader = GprimReader(source, self.meters_per_unit)
            self._readers[key] = reader
        return reader

    def _purpose_excluded(self, prim: Usd.Prim) -> bool:
        if not prim.IsA(UsdGeom.Imageable):
            return False
        attr = UsdGeom.Imageable(prim).GetPurposeAttr()
        return attr.HasAuthoredValue() and str(attr.Get()) not in self.purposes

    def _collect(self, root: Usd.Prim, memo, vis_root: Usd.Prim | None, depth: int,
                 gprims: list[_Gprim], instancers: list[_Instancer],
                 lights: list[_Light] | None) -> None:
        """Walk `root`'s subtree (instance proxies included): gprims, PointInstancers (whose
        prototypes are walked separately, not drawn in place) and lights."""
        predicate = Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)
        it = iter(Usd.PrimRange(root, predicate))
        skipped_types: set[str] = set()
        for prim in it:
            if self._purpose_excluded(prim):
                it.PruneChildren()
                continue
            type_name = prim.GetTypeName()
            if prim.IsA(UsdGeom.PointInstancer):
                it.PruneChildren()
                inst = _Instancer(prim, self._visibility_chain(prim, vis_root, memo))
                if depth >= _MAX_INSTANCER_DEPTH:
                    self._note(f"{prim.GetPath()}: PointInstancers nested deeper than "
                               f"{_MAX_INSTANCER_DEPTH} levels skipped")
                    continue
                self._collect_prototypes(inst, depth)
                instancers.append(inst)
            elif prim.IsA(UsdGeom.Mesh) or type_name in GprimReader.KINDS:
                gprims.append(_Gprim(prim, self._reader(prim),
                                     self._visibility_chain(prim, vis_root, memo), []))
            elif type_name in _UNSUPPORTED_GPRIMS:
                skipped_types.add(type_name)
            elif lights is not None and light_kind_of(prim):
                lights.append(_Light(prim, self._visibility_chain(prim, vis_root, memo)))
        for type_name in sorted(skipped_types):
            self._note(f"{root.GetPath()}: {type_name} prims are not drawn")

    def _collect_prototypes(self, inst: _Instancer, depth: int) -> None:
        schema = UsdGeom.PointInstancer(inst.prim)
        for path in schema.GetPrototypesRel().GetForwardedTargets():
            root = self._stage.GetPrimAtPath(path)
            proto = _Prototype(root)
            if not root or not root.IsActive():
                self._note(f"{inst.prim.GetPath()}: prototype {path} does not exist; its "
                           f"instances are skipped")
            else:
                # Visibility inside a prototype counts from its root down.
                self._collect(root, {}, root, depth + 1, proto.gprims, proto.instancers, None)
            inst.prototypes.append(proto)

    def _walk(self) -> None:
        self._collect(self._stage.GetPseudoRoot(), {}, None, 0, self._gprims, self._instancers,
                      self._lights)

    def _all_gprims(self) -> list[_Gprim]:
        """Gprims drawn in place and those inside PointInstancer prototypes (any depth)."""
        gprims = list(self._gprims)
        todo = list(self._instancers)
        while todo:
            inst = todo.pop()
            for proto in inst.prototypes:
                gprims.extend(proto.gprims)
                todo.extend(proto.instancers)
        return gprims

    def _bind_materials(self) -> None:
        """Resolve the bound material (preview purpose, falling back to all-purpose) of every
        gprim and materialBind subset in one batch."""
        gprims = self._all_gprims()
        prims, owners = [], []
        for g in gprims:
            prims.append(g.prim)
            owners.append((g, 0))
            if isinstance(g.reader, MeshReader) and g.reader.subsets:
                subsets = UsdGeom.Subset.GetGeomSubsets(UsdGeom.Imageable(g.prim),
                                                        UsdGeom.Tokens.face, "materialBind")
                for i, subset in enumerate(subsets, start=1):
                    prims.append(subset.GetPrim())
                    owners.append((g, i))
            g.materials = [None] * (1 + len(g.reader.subsets))
        if not prims:
            return
        bound, _ = UsdShade.MaterialBindingAPI.ComputeBoundMaterials(
            prims, UsdShade.Tokens.preview)
        for (g, group), mat in zip(owners, bound):
            if mat and group < len(g.materials):
                g.materials[group] = str(mat.GetPath())

    def _pick_camera(self, camera: str | None) -> Usd.Prim | None:
        predicate = Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)
        cameras = [p for p in Usd.PrimRange(self._stage.GetPseudoRoot(), predicate)
                   if p.IsA(UsdGeom.Camera)]
        if camera is None:
            primary = UsdUtils.GetPrimaryCameraName()
            named = [p for p in cameras if p.GetName() == primary]
            if named:
                return named[0]
            if cameras:  # usdrecord frames the stage too: its other cameras are only listed
                paths = [str(p.GetPath()) for p in cameras]
                self._note(f"no camera named {primary!r}: the stage is framed by the default "
                           f"camera; its cameras ({', '.join(paths[:5])}"
                           f"{', ...' if len(paths) > 5 else ''}) are used only when named "
                           f"(render --camera {paths[0]})")
            return None
        if camera.startswith("/"):
            if not Sdf.Path.IsValidPathString(camera):
                raise SceneError(f"{camera!r} is not a valid prim path", file=self.source)
            prim = self._stage.GetPrimAtPath(camera)
            if not prim:
                raise SceneError("camera prim not found" + _listing(cameras), file=self.source,
                                 prim=camera)
            if not prim.IsA(UsdGeom.Camera):
                raise SceneError(f"is a {prim.GetTypeName() or 'typeless prim'}, not a Camera"
                                 + _listing(cameras), file=self.source, prim=camera)
            return prim
        named = [p for p in cameras if p.GetName() == camera]
        if not named:
            raise SceneError(f"no camera named {camera!r}" + _listing(cameras), file=self.source)
        return named[0]

    # -- instancing -----------------------------------------------------------------------
    def _instanced(self, inst: _Instancer, tc, world, shown, depth, warnings):
        """(gprim, (K, 4, 4) gprim-to-instancer transforms) for the visible instances."""
        schema = UsdGeom.PointInstancer(inst.prim)
        count = len(inst.prototypes)
        problem = instancer_problem(schema, tc, count)
        if problem is not None:
            warnings.append(problem)
            return []
        transforms, proto_index = instance_transforms(schema, tc, self.meters_per_unit)
        out = []
        for j, proto in enumerate(inst.prototypes):
            if not proto.root:
                continue
            xj = transforms[proto_index == j]
            if not len(xj):
                continue
            root_inverse = np.linalg.inv(world(proto.root))
            for g in proto.gprims:
                if shown(g.visibility):
                    out.append((g, xj @ (root_inverse @ world(g.prim))))
            for inner in proto.instancers:
                if not shown(inner.visibility):
                    continue
                to_root = root_inverse @ world(inner.prim)
                for g, inner_xf in self._instanced(inner, tc, world, shown, depth + 1, warnings):
                    combined = xj[:, None] @ (to_root @ inner_xf)[None]
                    out.append((g, combined.reshape(-1, 4, 4)))
        return out


def _primvars_of(primvars: dict[str, np.ndarray], data: MaterialData | None
                 ) -> dict[str, np.ndarray]:
    """The primvars of a surface that its own material reads (face groups share a reader)."""
    wanted = set(data.primvar_inputs.values()) if data is not None else set()
    return {n: v for n, v in primvars.items() if n in wanted}


def load_scene(stage_or_path, time: float | None = None, *, aspect: float | None = None,
               **kw) -> Scene:
    """The Scene of a stage or file at one time code (None: the start time code); `aspect`
    as in StageScene.frame."""
    return StageScene(stage_or_path, **kw).frame(time, aspect=aspect)


def _primvar_input_problems(prim_path: str, primvars: dict[str, np.ndarray],
                            data: MaterialData | None) -> list[str]:
    """What the renderer must repair in the primvars a material's readers feed: NaN or
    infinite values (they read 0) and a varying primvar on useSpecularWorkflow, which switches
    a whole surface's model (its first value is used)."""
    found = []
    for name, primvar in (data.primvar_inputs.items() if data is not None else ()):
        values = primvars.get(primvar)
        if values is None or not len(values):
            continue
        values = np.asarray(values, np.float64).reshape(len(values), -1)
        if not np.isfinite(values).all():
            found.append(f"{prim_path}: primvar {primvar!r} holds NaN or infinite values; "
                         f"{data.path} input {name} reads 0 there")
        if name == "useSpecularWorkflow" and not np.all(values[:, 0] == values[0, 0]):
            found.append(f"{prim_path}: {data.path} input {name} reads primvar {primvar!r}, "
                         f"which varies over the mesh: {name} takes one value for a whole "
                         f"surface; its first value used")
    return found


def _listing(cameras: list[Usd.Prim]) -> str:
    if not cameras:
        return "; the stage has no cameras"
    names = ", ".join(str(p.GetPath()) for p in cameras[:10])
    return f"; cameras on the stage: {names}" + (" ..." if len(cameras) > 10 else "")


def _open(stage_or_path, load_payloads: bool) -> tuple[Usd.Stage, str]:
    if isinstance(stage_or_path, Usd.Stage):
        stage = stage_or_path
        if load_payloads:
            stage.Load()
        layer = stage.GetRootLayer()
        source = layer.realPath or (layer.identifier if not layer.anonymous else "<memory>")
        return stage, source
    path = os.fspath(stage_or_path)
    if not Path(path).is_file():
        raise SceneError("no such file" if not Path(path).exists() else "not a file", file=path)
    load = Usd.Stage.LoadAll if load_payloads else Usd.Stage.LoadNone
    try:
        stage = Usd.Stage.Open(path, load)
    except Tf.ErrorException as exc:
        raise SceneError(f"cannot open the stage: {usd_error_text(exc)}", file=path) from None
    if stage is None:
        raise SceneError("cannot open the stage", file=path)
    return stage, path


def _said_by(message: str, errors: list[str]) -> bool:
    """Whether a USD warning repeats one of the stage's composition errors (already noted)."""
    core = message.split(" (instantiating stage", 1)[0]
    return any(e.split(" -- ", 1)[0].rstrip(".") in core or core in e for e in errors if e)


def _meters_per_unit(stage: Usd.Stage, source: str) -> float:
    mpu = float(UsdGeom.GetStageMetersPerUnit(stage))
    if not math.isfinite(mpu) or mpu <= 0.0:
        raise SceneError(f"metersPerUnit must be a positive number, got {mpu:g}", file=source,
                         attribute="metersPerUnit")
    return mpu


def _one_textured_dome(lights: list[LightData], warnings: list[str]) -> list[LightData]:
    """The renderer lights a scene with one environment map: domes after the first textured
    one keep their uniform radiance (with a warning)."""
    out, seen = [], None
    for light in lights:
        if light.kind == "dome" and light.texture_file:
            if seen is None:
                seen = light.prim_path
            else:
                warnings.append(f"{light.prim_path}: only one textured dome is drawn "
                                f"({seen}); this one is drawn uniform")
                light = dataclasses.replace(light, texture_file=None)
        out.append(light)
    return out


def _bounds(meshes: list[MeshItem]) -> tuple[np.ndarray, np.ndarray]:
    """World-space box of every mesh (exact for plain meshes, through the local box corners
    for instanced ones). Zero box at the origin for an empty scene."""
    los, his = [], []
    for m in meshes:
        if not len(m.positions):
            continue
        if m.instance_transforms is None:
            p = m.positions @ m.local_to_world[:3, :3].T + m.local_to_world[:3, 3]
        else:
            p = np.array(draw_bounds(m))
        los.append(p.min(axis=0))
        his.append(p.max(axis=0))
    if not los:
        return np.zeros(3), np.zeros(3)
    return np.min(los, axis=0), np.max(his, axis=0)
