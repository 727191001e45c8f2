"""The one rule between render and validate: what the renderer would drop, repair, refuse or
turn into a non-finite pixel, validate reports, in the renderer's own words.

`check_render_readiness` does not keep a second copy of the renderer's checks: it runs the
loader (`StageScene.frame`, in its collect-errors mode) at a few time codes and turns every
warning and error of those frames into a Problem, with the prim and attribute the message
names. It adds what the loader leaves to the GPU side: each texture is read with the
renderer's reader, and each camera on the stage (not only the one a render would pick) is
checked with the loader's camera check.

Severity: an asset problem (a mesh skipped, NaN repaired, a light that overflows) is an error;
what is lossy but intended often (zero-area triangles dropped, a material without a preview
surface) a warning; what only this renderer or this host cannot do (BasisCurves not drawn, a
CylinderLight approximated, a .mtlx reference usd-core cannot compose) is info.
"""
from __future__ import annotations

import re

from pxr import Sdf, Usd, UsdGeom, UsdValidation

from .problems import ERROR, INFO, WARNING, Problem, rule_name

RENDER_READINESS = rule_name("RenderReadiness")

# The time codes loaded: the start and end of the authored range and evenly spaced frames
# between them, MAX_TIMES in all, and every distinct time sample authored on the stage (the
# union over its attributes, prototypes included), so a value that is bad only at one key is
# found whatever the number of keys. The loader's readers keep what does not vary (a mesh's
# topology and points without time samples are read once), and textures are read once per
# run, so a time code costs only what varies at it.
MAX_TIMES = 3

# Phrases of loader/renderer messages about what this renderer or host cannot do.
LIMITATION_PHRASES = (
    "drawn with their mean radius", "its first value used", "RectLight texture ignored",
    "approximated by a sphere light", "nested deeper than", "prims are not drawn",
    "is not supported", "not supported; fallback used", "strongest are used",
    "lights are not supported", ".mtlx", "drawn with displayColor",
)
# A material with no surface shader at all (a sparkle-only material, as `author --create`
# makes) draws its prims with displayColor under the sparkle: the documented fallback, so it is
# info ("drawn with displayColor" above), reported in render's words; `author --bind` warns
# when such a material replaces a look.
# A camera not named main_cam is framed by default, as usdrecord does: that says nothing about
# the asset, so it is not a finding.
IGNORED_PHRASES = ("the stage is framed by the default camera",)
# Phrases of messages about lossy but common authoring (not an error).
WARNING_PHRASES = (
    "degenerate (zero-area) triangles dropped", "faces with fewer than 3 vertices dropped",
    "emits no light", "texture for", "K; clamped to",
)


_AT_TIME = re.compile(r" at time [-+0-9.eE]+")


def severity_of(message: str) -> str:
    """INFO for a renderer or host limit, WARNING for common lossy authoring, else ERROR."""
    if any(p in message for p in LIMITATION_PHRASES):
        return INFO
    if any(p in message for p in WARNING_PHRASES):
        return WARNING
    return ERROR


def check_times(stage: Usd.Stage, time_range: UsdValidation.ValidationTimeRange) -> list[float]:
    """The time codes whose frames are loaded (see MAX_TIMES)."""
    interval = time_range.GetInterval()
    if not interval.IsEmpty() and interval.GetMin() == interval.GetMax():
        return [float(interval.GetMin())]
    start, end = float(stage.GetStartTimeCode()), float(stage.GetEndTimeCode())
    keys = authored_sample_times(stage)
    if not stage.HasAuthoredTimeCodeRange() or end <= start:
        return sorted({start} | keys)
    steps = min(MAX_TIMES - 1, max(1, int(end - start)))
    return sorted({start + (end - start) * i / steps for i in range(steps + 1)} | keys)


def authored_sample_times(stage: Usd.Stage) -> set[float]:
    """Every distinct time sample authored on the stage's prims and prototypes."""
    times: set[float] = set()
    roots = [stage.GetPseudoRoot(), *stage.GetPrototypes()]
    for root in roots:
        for prim in Usd.PrimRange(root):
            for attr in prim.GetAttributes():
                if attr.GetNumTimeSamples():
                    times.update(attr.GetTimeSamples())
    return times


def _split(message: str) -> tuple[str | None, str]:
    """(prim path, rest) of a loader message `"/Prim: text"` or `"/Prim.attr: text"`."""
    head, sep, rest = message.partition(": ")
    # (a file path such as "/x/looks.mtlx:7" is not a prim path: Sdf says so, quietly, unlike
    # Sdf.Path(text))
    if sep and head.startswith("/") and " " not in head and Sdf.Path.IsValidPathString(head):
        return head, rest
    return None, message


def _locate(stage: Usd.Stage, head: str | None, text: str) -> tuple[str | None, str | None]:
    """(prim, attribute) a message is about: its prim prefix, and the first of the prim's
    property names the text mentions (or the property in the prefix)."""
    if head is None:
        return None, None
    prim_path, _, prop = head.partition(".")
    prim = stage.GetPrimAtPath(prim_path)
    if prop:
        return prim_path, prop
    if not prim:
        return prim_path, None
    best = None
    for name in prim.GetPropertyNames():
        m = re.search(rf"(?<![\w:]){re.escape(name)}(?![\w:])", text)
        if m and (best is None or m.start() < best[0]):
            best = (m.start(), name)
    return prim_path, best[1] if best else None


def _texture_problems(frame, read_problems: dict[str, str | None]) -> list[str]:
    """What the renderer says of the frame's textures: unreadable files (read with its
    reader), and textures of a mesh without texture coordinates (ignored), in its words."""
    from ..scene.images import (TEXTURE_INPUTS, texture_read_problem,
                                texture_without_uvs_message, unreadable_texture_message)
    found = []
    for path, material in frame.materials.items():
        if material.mtlx_shader is not None:
            continue  # its images: MaterialXNetworks names the .mtlx file and node input
        for name, ref in material.textures.items():
            if name not in TEXTURE_INPUTS:
                continue
            if ref.file not in read_problems:  # each file read once per run
                read_problems[ref.file] = texture_read_problem(ref.file)
            why = read_problems[ref.file]
            if why is not None:
                found.append(unreadable_texture_message(path, name, why))
    for item in frame.meshes:
        material = frame.materials.get(item.material_path) if item.material_path else None
        if material is None or material.mtlx is not None or item.uvs is not None \
                or len(item.indices) == 0:
            continue  # a MaterialX program binds its own images (renderer._material_inputs)
        found.extend(texture_without_uvs_message(item.prim_path, name)
                     for name in material.textures if name in TEXTURE_INPUTS)
    return found


def _light_limit_problems(frame) -> list[str]:
    """The draws render would give only the MAX_LIGHTS strongest of the lights reaching
    them, counted as the renderer counts at its default settings (scene/light_reach.py:
    the default light cutoff; a tiled draw (tiles_lights) takes its TILED_LIGHT_KINDS lights
    from its tile lists, those lights then not in its list), in its words."""
    from ..scene.light_reach import (LIGHT_CUTOFF, MAX_LIGHTS, TILED_LIGHT_KINDS, cull_lights,
                                     draw_bounds, light_reaches, tiles_lights,
                                     too_many_lights_message)
    if len(frame.lights) <= MAX_LIGHTS:
        return []
    items = [item for item in frame.meshes if len(item.indices)]
    boxes = [draw_bounds(item) for item in items]
    reaches = light_reaches(frame.lights, boxes, LIGHT_CUTOFF)
    scene_local = sum(x.kind in TILED_LIGHT_KINDS for x in frame.lights)
    found = []
    for item, (lo, hi) in zip(items, boxes):
        material = frame.materials.get(item.material_path) if item.material_path else None
        culled = cull_lights(frame.lights, lo, hi, reaches)
        local = sum(x.kind in TILED_LIGHT_KINDS for x in culled)
        if tiles_lights(scene_local, local, material is not None and material.mtlx is not None):
            culled = [x for x in culled if x.kind not in TILED_LIGHT_KINDS]
        if len(culled) > MAX_LIGHTS:
            found.append(too_many_lights_message(item.prim_path, len(culled), MAX_LIGHTS))
    return found


def _primvar_problems(frame) -> list[str]:
    """What render says of a draw's per-vertex primvar inputs (scene/primvar_inputs): inputs
    beyond the packed attributes take their primvar's first value, and a skinned draw whose
    inputs leave no room for the rest pose has its object-space sparkle follow the deformed
    mesh; in its words."""
    from ..scene.primvar_inputs import primvar_layout, rest_pose_problem
    found: list[str] = []
    for item in frame.meshes:
        material = frame.materials.get(item.material_path) if item.material_path else None
        if material is None or not len(item.indices):
            continue
        layout = primvar_layout(item, material, dict(material.inputs), found)
        sparkle = material.sparkle
        if (sparkle is None or sparkle.method == "none" or sparkle.space != "object"
                or item.rest_positions is None or item.rest_rotations is None):
            continue
        problem = rest_pose_problem(item.prim_path, tuple(name for name, _ in layout))
        if problem:
            found.append(problem)
    return found


def check_render_readiness(stage: Usd.Stage, time_range: UsdValidation.ValidationTimeRange
                           ) -> list[Problem]:
    """Every warning and error of the frames render would make of `stage` (see module doc)."""
    from ..scene.errors import LOG

    disabled, LOG.disabled = LOG.disabled, True  # the findings are returned, not logged
    try:
        return _render_readiness(stage, time_range)
    finally:
        LOG.disabled = disabled


def _render_readiness(stage: Usd.Stage, time_range) -> list[Problem]:
    from ..scene import SceneError, StageScene
    from ..scene.cameras import camera_problems
    from ..scene.xforms import to_column

    try:
        scene = StageScene(stage)
    except SceneError as exc:
        return [Problem(RENDER_READINESS, ERROR, f"render refuses the stage: {exc.reason}",
                        exc.prim, exc.attribute)]
    problems: list[Problem] = []
    seen: set[str] = set()

    def add(message: str, time: float | None, severity: str | None = None,
            prim: str | None = None, attribute: str | None = None) -> None:
        key = _AT_TIME.sub("", message)  # a finding that lasts is reported at its first time
        if key in seen or message.startswith("composition error:") or any(
                p in message for p in IGNORED_PHRASES):
            return  # composition errors come from USD's own composition validator
        seen.add(key)
        head, text = _split(message)
        found_prim, found_attr = _locate(stage, head, text)
        problems.append(Problem(RENDER_READINESS, severity or severity_of(message),
                                text if found_prim or prim else message, prim or found_prim,
                                attribute or found_attr, time))

    times = check_times(stage, time_range)
    texture_reads: dict[str, str | None] = {}
    cameras = [p for p in stage.Traverse() if p.IsA(UsdGeom.Camera)]
    for index, t in enumerate(times):
        shown_time = None if index == 0 else t
        errors: list[SceneError] = []
        frame = scene.frame(t, errors=errors)
        for error in errors:
            add(error.located, shown_time, ERROR, error.prim, error.attribute)
        for message in frame.warnings:
            add(message, shown_time)
        for message in _texture_problems(frame, texture_reads):
            add(message, shown_time)
        for message in _light_limit_problems(frame):  # lights left out of the image
            add(message, shown_time, WARNING)
        for message in _primvar_problems(frame):  # inputs not drawn per vertex
            add(message, shown_time, WARNING)
        tc = Usd.TimeCode(t)
        xf = UsdGeom.XformCache(tc)
        for camera in cameras:
            world = to_column(xf.GetLocalToWorldTransform(camera), 1.0)
            for attribute, why in camera_problems(camera, world, tc):
                add(f"{camera.GetPath()}.{attribute}: {why}", shown_time, ERROR,
                    str(camera.GetPath()), attribute)
    return problems
