"""The viewer's state and edit logic, with no UI: the window, the `--script` runner and the
tests all drive a `ViewerSession` through the same methods.

A session holds the stage (through `StageScene`), the edit-target layer, the camera (the
stage's, until the user moves; then a `FreeCamera`), the current time, the undo stack of
sparkle edits, and the image being refined. `draw()` makes one frame with the same
`Renderer` as `usdsparkle render`: after any change one sample per pixel, then, while nothing
changes, the K x K supersampled image strip by strip (`Renderer.render_rows`), so a still view
converges to exactly what `render --ssaa K` writes.

Stage changes arrive as `Usd.Notice.ObjectsChanged`: a value change on a material only
re-reads the frame's values (geometry stays on the GPU, textures stay loaded); a change to
geometry or to the stage's structure rebuilds the StageScene. Layers changed on disk by
another program are reloaded by `poll_files()` (the live link).
"""
from __future__ import annotations

import contextlib
import json
import os
import resource
import time as _time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from pxr import Sdf, Tf, Usd, UsdGeom, UsdShade

from ..atomic import save_layer_atomically
from ..core import methods
from ..material import (apply_method_apis, author_sparkle_input, authoring_clashes, has_sparkle,
                        material_method, unread_inputs_message)
from ..core.params import METHODS, PARAMETERS, QUALITIES, SPEC_BY_NAME, parse_value
from ..render import Renderer
from ..batch import RenderJob, aov_pixels, frame_metadata, scene_mtime_ns
from ..render.imagefile import write_image
from ..scene import StageScene
from ..scene.errors import SceneError
from ..scene.light_reach import draw_bounds
from .freecam import FreeCamera

DEFAULT_SSAA = 4
# The viewer's speed goal (issue 13): interaction frames at TARGET_FPS or more (the viewer
# study, bench/viewer.py, checks each run against it). Interaction frames are drawn at 1/d of
# the viewport's width and height, d adapted after each one so that its drawing stays within
# INTERACTION_BUDGET_MS: DRAW_SHARE of a frame at TARGET_FPS, the rest left to the display.
TARGET_FPS = 15.0
DRAW_SHARE = 0.75
INTERACTION_DIVISORS = (1, 2, 3, 4, 6, 8)
INTERACTION_BUDGET_MS = DRAW_SHARE * 1000.0 / TARGET_FPS  # 50 ms
AOVS = ("beauty", "sparkle", "normal", "depth")


class EditError(ValueError):
    """A refused edit (unknown prim or input, invalid value); nothing was authored."""


def value_text(value: Any) -> str:
    """A value as `author --set` spells it (`80`, `1,0.9,0.8`, `world`)."""
    if isinstance(value, (list, tuple)):
        return ",".join(value_text(v) for v in value)
    if isinstance(value, bool):
        return str(value).lower()
    return str(value)


@dataclass
class Edit:
    """One authored sparkle input and what the edit layer held there before."""

    material: str
    name: str
    value: Any
    time: float | None              # None: the default value
    before: Any = None              # the layer's previous opinion (None: there was none)
    spec_existed: bool = True       # the attribute spec was on the layer before
    new_prim_specs: tuple[str, ...] = ()  # prim specs the edit created on the layer (overs)
    added_apis: tuple[str, ...] = ()  # method APIs the edit applied (a method edit)


@dataclass
class Pick:
    """What a viewport pixel shows: the prim, its bound material, that material's sparkle
    method and the shader variant the prim is drawn with."""

    prim_path: str
    material: str | None
    method: str
    variant: str
    bounds: tuple[np.ndarray, np.ndarray]   # world box of the picked prim, metres


@dataclass
class FrameStats:
    frames: int = 0
    frame_ms: list[float] = field(default_factory=list)
    interaction_ms: list[float] = field(default_factory=list)  # 1-sample frames
    refine_ms: list[float] = field(default_factory=list)       # K x K strips
    edit_to_frame_ms: list[float] = field(default_factory=list)
    uploads_first_frame: int | None = None
    uploads: int = 0


class ViewerSession:
    """See the module docstring. `layer`: the edit target (default: the root layer).
    `interactive_divisor`: draw interaction frames at 1/d size (None: adapt d to the budget)."""

    def __init__(self, path: str, *, camera: str | None = None, layer: Sdf.Layer | None = None,
                 resolution: tuple[int, int] = (960, 540), time: float | None = None,
                 ssaa: int = DEFAULT_SSAA, stage: Usd.Stage | None = None,
                 interactive_divisor: int | None = None):
        self.path = str(path)
        self._camera_arg = camera
        self.scene_source = StageScene(stage if stage is not None else self.path, camera=camera)
        self.stage: Usd.Stage = self.scene_source.stage
        self.layer = layer or self.stage.GetRootLayer()
        self.stage.SetEditTarget(Usd.EditTarget(self.layer))
        self.width, self.height = resolution
        self.ssaa = int(ssaa)
        self.time = self.scene_source.frame_range[0] if time is None else float(time)
        self.aov = "beauty"
        self.compare: tuple[str, str] | None = None
        self.divider = 0.5
        self.exposure = 0.0
        # Renderers that share one set of GPU caches (programs, geometry, textures): the still
        # one draws the K x K strips; the interaction ones 1 sample per pixel at 1/d size.
        self.still = Renderer(self.width, self.height, ssaa=self.ssaa)
        self._interaction: dict[int, Renderer] = {}
        self.interaction_divisor = 1 if interactive_divisor is None else interactive_divisor
        self._adapt = interactive_divisor is None
        self.last_renderer = self.still
        self.free: FreeCamera | None = None
        self.undo_stack: list[Edit] = []
        self.redo_stack: list[Edit] = []
        self.dirty = False
        self.messages: list[str] = []
        self.stats = FrameStats()
        self._scene = None
        self._image: np.ndarray | None = None
        self._preview: np.ndarray | None = None
        self._strips_done: int | None = None  # None: the next frame is a 1-sample frame
        self._pending_edit: float | None = None
        self._rebuild = False
        self._mtimes = self._layer_mtimes()
        self._listener = Tf.Notice.Register(Usd.Notice.ObjectsChanged, self._on_objects_changed,
                                            self.stage)
        if not self.sparkle_materials():
            self.messages.append(f"{self.path}: no material with SparkleMaterialAPI on this stage "
                                 "(nothing to tune; the view still draws)")

    # -- what is on the stage --------------------------------------------------------------
    def sparkle_materials(self) -> list[str]:
        """Paths of every Material with SparkleMaterialAPI, in stage order."""
        return [str(p.GetPath()) for p in self.stage.Traverse()
                if p.IsA(UsdShade.Material) and has_sparkle(p)]

    def cameras(self) -> list[str]:
        return [str(p.GetPath()) for p in self.stage.Traverse() if p.IsA(UsdGeom.Camera)]

    def input_value(self, material: str, name: str) -> Any:
        """The composed value of a sparkle input at the current time (fallback if unauthored)."""
        spec = SPEC_BY_NAME[name]
        inp = UsdShade.Material(self.stage.GetPrimAtPath(material)).GetInput(f"sparkle:{name}")
        value = inp.Get(self._time_code()) if inp else None
        if value is None:
            return spec.default
        return tuple(float(c) for c in value) if spec.usd_type == "color3f" else value

    def is_time_sampled(self, material: str, name: str) -> bool:
        """True when the input has time samples: edits then author a sample at the current time."""
        inp = UsdShade.Material(self.stage.GetPrimAtPath(material)).GetInput(f"sparkle:{name}")
        return bool(inp) and inp.GetAttr().GetNumTimeSamples() > 0

    # -- edits -----------------------------------------------------------------------------
    def check_edit(self, material: str, name: str, value: Any) -> tuple[Any, Usd.Prim]:
        """The parsed value and the material prim, or EditError with `author`'s message."""
        prim = self.stage.GetPrimAtPath(material) if Sdf.Path.IsValidPathString(material) else None
        if not prim:
            raise EditError(f"{self.path}: no prim {material}")
        if not prim.IsA(UsdShade.Material) or not has_sparkle(prim):
            raise EditError(f"{self.path}: {material} is not a Material with SparkleMaterialAPI")
        spec = SPEC_BY_NAME.get(name)
        if spec is None:
            raise EditError(f"unknown sparkle input {name!r}; known: " + ", ".join(SPEC_BY_NAME))
        try:
            parsed = parse_value(spec, value_text(value))
        except ValueError as exc:
            raise EditError(f"{material}: {exc}") from None
        method = methods.get(parsed) if name == "method" else \
            material_method(prim, self._time_code())
        if method is not None and not methods.reads_input(method, name):
            raise EditError(unread_inputs_message(prim, method, [name]))
        clashes = authoring_clashes(prim, [name])
        if clashes:
            raise EditError("; ".join(clashes))
        return parsed, prim

    def method_inputs(self, material: str) -> list[str]:
        """The inputs the material's method reads (what the panel shows): the paper's and the
        method's own; the paper's alone for an unknown method token."""
        method = material_method(self.stage.GetPrimAtPath(material), self._time_code())
        return [spec.name for spec in PARAMETERS
                if methods.reads_input(method or methods.PAPER, spec.name)]

    def set_input(self, material: str, name: str, value: Any, coalesce: bool = False) -> Edit:
        """Author a sparkle input on the edit layer (at the current time if it is time-sampled,
        else as the default). Raises EditError, authoring nothing, for a refused value.
        `coalesce`: fold into the last edit when it set the same input (one undo step for a
        whole slider drag)."""
        parsed, prim = self.check_edit(material, name, value)
        edit = Edit(material, name, parsed,
                    self.time if self.is_time_sampled(material, name) else None)
        last = self.undo_stack[-1] if self.undo_stack else None
        if coalesce and name != "method" and last is not None and not self.redo_stack and \
                (last.material, last.name, last.time) == (edit.material, edit.name, edit.time):
            last.value = parsed
            self._author(last)
            return last
        attr_path = prim.GetPath().AppendProperty(SPEC_BY_NAME[name].attr_name)
        spec = self.layer.GetAttributeAtPath(attr_path)
        edit.spec_existed = spec is not None
        edit.new_prim_specs = tuple(str(p) for p in prim.GetPath().GetPrefixes()
                                    if self.layer.GetPrimAtPath(p) is None)
        if spec is not None:
            edit.before = (self.layer.QueryTimeSample(attr_path, edit.time) if edit.time is not None
                           else (spec.default if spec.HasDefaultValue() else None))
        self._author(edit)
        self.undo_stack.append(edit)
        self.redo_stack.clear()
        return edit

    def undo(self) -> Edit | None:
        if not self.undo_stack:
            return None
        edit = self.undo_stack.pop()
        attr_path = Sdf.Path(edit.material).AppendProperty(SPEC_BY_NAME[edit.name].attr_name)
        spec = self.layer.GetAttributeAtPath(attr_path)
        with Sdf.ChangeBlock():
            if edit.added_apis:
                self._remove_applied(edit.material, edit.added_apis)
            if edit.time is not None:
                if edit.before is None:
                    self.layer.EraseTimeSample(attr_path, edit.time)
                else:
                    self.layer.SetTimeSample(attr_path, edit.time, edit.before)
            elif edit.before is None:
                spec.ClearDefaultValue()
            else:
                spec.default = edit.before
            if not edit.spec_existed and not spec.HasDefaultValue() and \
                    not self.layer.GetNumTimeSamplesForPath(attr_path):
                spec.owner.RemoveProperty(spec)
            for path in reversed(edit.new_prim_specs):  # the overs the edit made, if now empty
                created = self.layer.GetPrimAtPath(path)
                if created is not None and created.IsInert():
                    parent = created.nameParent or self.layer.pseudoRoot
                    del parent.nameChildren[created.name]
        self.redo_stack.append(edit)
        self._edited()
        return edit

    def redo(self) -> Edit | None:
        if not self.redo_stack:
            return None
        edit = self.redo_stack.pop()
        self._author(edit)
        self.undo_stack.append(edit)
        return edit

    def _author(self, edit: Edit) -> None:
        material = UsdShade.Material(self.stage.GetPrimAtPath(edit.material))
        if edit.name == "method":  # the method's API, as `author` applies it
            edit.added_apis = apply_method_apis(material.GetPrim(), methods.get(edit.value))
        author_sparkle_input(material, SPEC_BY_NAME[edit.name], edit.value, edit.time)
        self._edited()

    def _remove_applied(self, material: str, apis: tuple[str, ...]) -> None:
        """Take the API names an edit prepended off the edit layer's apiSchemas again."""
        prim_spec = self.layer.GetPrimAtPath(material)
        if prim_spec is None or not prim_spec.HasInfo("apiSchemas"):
            return
        listop = prim_spec.GetInfo("apiSchemas")
        listop.prependedItems = [a for a in listop.prependedItems if a not in apis]
        if listop.isExplicit or any((listop.prependedItems, listop.appendedItems,
                                     listop.deletedItems)):
            prim_spec.SetInfo("apiSchemas", listop)
        else:
            prim_spec.ClearInfo("apiSchemas")

    def _edited(self) -> None:
        self.dirty = self.layer.dirty
        self._pending_edit = _time.perf_counter()
        self._moved()

    def save(self) -> bool:
        """Write the edit layer atomically with the writer `usdsparkle author` uses; False (and
        nothing written) when the layer holds no unsaved edit: the user's file is rewritten only
        when they changed it. A layer that cannot be written in place (a .usdz package) raises
        OSError before anything is written."""
        if not self.layer.dirty:
            return False
        save_layer_atomically(self.layer)
        self.layer.SetPermissionToEdit(True)
        self.dirty = False
        # The file on disk is now ours: not an external change for the live link.
        self._mtimes = self._layer_mtimes()
        return True

    # -- camera and time -------------------------------------------------------------------
    def _free_camera(self) -> FreeCamera:
        if self.free is None:
            scene = self.scene()
            self.free = FreeCamera.from_camera(scene.camera, scene.up_axis, scene.bounds_min,
                                               scene.bounds_max)
        return self.free

    def orbit(self, degrees_x: float, degrees_y: float) -> None:
        self._free_camera().orbit(degrees_x, degrees_y)
        self._moved()

    def dolly(self, factor: float) -> None:
        self._free_camera().dolly(factor)
        self._moved()

    def pan(self, dx: float, dy: float) -> None:
        self._free_camera().pan(dx, dy, self.height)
        self._moved()

    def frame_all(self) -> None:
        scene = self.scene()
        self._free_camera().frame(scene.bounds_min, scene.bounds_max)
        self._moved()

    def use_stage_camera(self, path: str | None) -> None:
        """Look through a stage camera (None: the one the stage picks); the free camera is
        dropped until the next move."""
        try:
            self.scene_source = StageScene(self.stage, camera=path)
        except SceneError as exc:
            raise EditError(str(exc)) from None
        self._camera_arg = path
        self.free = None
        self._scene = None
        self._moved()

    def set_time(self, t: float) -> None:
        self.time = float(t)
        self._scene = None
        self._moved()

    def set_aov(self, aov: str) -> None:
        if aov not in AOVS:
            raise EditError(f"unknown AOV {aov!r}; choose from {', '.join(AOVS)}")
        self.aov = aov
        self._moved()

    def _moved(self) -> None:
        self._strips_done = None

    def _time_code(self) -> Usd.TimeCode:
        return Usd.TimeCode(self.time)

    # -- compare and picking ---------------------------------------------------------------
    def set_compare(self, kind: str | None, value: str | None = None,
                    divider: float = 0.5) -> None:
        """Split view: the right of `divider` (a fraction of the width) draws every sparkle
        material with method (kind "method") or quality mode (kind "quality") `value`; the left
        as authored. kind None: no split."""
        if kind is not None:
            choices = {"method": METHODS, "quality": QUALITIES}.get(kind)
            if choices is None:
                raise EditError(f"compare {kind!r}: choose method or quality")
            if value not in choices:
                raise EditError(f"compare {kind} {value!r}: choose from {', '.join(choices)}")
        self.compare = None if kind is None else (kind, value)
        self.divider = min(max(float(divider), 0.0), 1.0)
        self._moved()

    def _compared(self, scene):
        """The scene with every sparkle material switched to the compare setting."""
        kind, value = self.compare
        field_name = "method" if kind == "method" else "quality"
        materials = {path: (replace(m, sparkle=m.sparkle.replace(**{field_name: value}))
                            if m.sparkle is not None else m)
                     for path, m in scene.materials.items()}
        return replace(scene, materials=materials)

    def _split(self, render, scene) -> np.ndarray:
        """render(scene) as authored, its columns right of the divider from the compare scene."""
        left = render(scene)
        if self.compare is None:
            return left
        right = render(self._compared(scene))
        column = int(round(self.divider * left.shape[1]))
        out = left.copy()
        out[:, column:] = right[:, column:]
        return out

    def pick(self, x: int, y: int) -> Pick | None:
        """What viewport pixel (x, y) (0, 0 = top left) shows; None for the background."""
        scene = self.scene()
        if not (0 <= x < self.width and 0 <= y < self.height):
            return None
        from ..render.renderer import effective_method
        from ..render.visibility import render_visibility
        ids = render_visibility(scene, self.width, self.height, 1, meshes=self.still.meshes)
        index = int(ids["item"][y, x])
        if index < 0:
            return None
        item = scene.meshes[index]
        material = scene.materials.get(item.material_path) if item.material_path else None
        key = self.still.variant_key_of(scene, index)
        return Pick(item.prim_path, item.material_path, effective_method(material, None),
                    key.label() if key is not None else "not drawn", draw_bounds(item))

    def frame_box(self, bounds: tuple[np.ndarray, np.ndarray]) -> None:
        """Frame a box (e.g. the picked prim's) with the free camera."""
        self._free_camera().frame(*bounds)
        self._moved()

    # -- stage changes ---------------------------------------------------------------------
    def _on_objects_changed(self, notice, sender) -> None:
        """A value on a material or light: read the frame again (GPU geometry and textures
        stay). A prim added or removed, or geometry changed: rebuild the StageScene too."""
        for path in notice.GetResyncedPaths():
            if path.IsPrimPath() or path.IsAbsoluteRootPath() or self._is_geometry(path):
                self._rebuild = True
        for path in notice.GetChangedInfoOnlyPaths():
            if self._is_geometry(path):
                self._rebuild = True  # geometry readers cache their arrays: read them again
        self._scene = None
        self._moved()

    def _is_geometry(self, path: Sdf.Path) -> bool:
        prim = self.stage.GetPrimAtPath(path.GetPrimPath())
        return bool(prim) and (prim.IsA(UsdGeom.Gprim) or prim.IsA(UsdGeom.PointInstancer))

    def _layer_mtimes(self) -> dict[str, float]:
        out = {}
        for layer in self.stage.GetUsedLayers():
            if layer.realPath and not layer.anonymous:
                with contextlib.suppress(OSError):
                    out[layer.identifier] = os.stat(layer.realPath).st_mtime_ns
        return out

    def poll_files(self) -> list[str]:
        """Reload layers whose file changed on disk since it was read or saved (the live
        link). A layer with unsaved edits here is not reloaded (a message says so)."""
        now = self._layer_mtimes()
        changed = [ident for ident, m in now.items() if self._mtimes.get(ident) not in (None, m)]
        reloaded = []
        for ident in changed:
            layer = Sdf.Layer.Find(ident)
            if layer is None:
                continue
            if layer.dirty:
                self.messages.append(f"{layer.realPath} changed on disk but has unsaved edits "
                                     "here; not reloaded (save or undo them first)")
                continue
            layer.Reload(force=True)
            reloaded.append(layer.realPath)
        self._mtimes = now
        if reloaded:
            self._rebuild = True
            self._scene = None
            self._moved()
        return reloaded

    # -- frames ----------------------------------------------------------------------------
    def scene(self):
        """The Scene being drawn: the stage at the current time, seen by the current camera."""
        if self._rebuild:
            self._rebuild = False
            self.scene_source = StageScene(self.stage, camera=self._camera_arg)
            self._scene = None
        if self._scene is None:
            self._scene = self.scene_source.frame(self.time, aspect=self.width / self.height)
        if self.free is not None:
            return replace(self._scene, camera=self.free.camera())
        return self._scene

    @property
    def converged(self) -> bool:
        return self._strips_done is not None and self._strips_done >= self.strip_count

    @property
    def strip_count(self) -> int:
        return self.ssaa * self.ssaa

    @property
    def samples_per_pixel(self) -> float:
        """Mean samples per pixel of the image shown."""
        if self._image is None or self._strips_done is None:
            return 0.0
        done = self._strips_done / self.strip_count
        return 1.0 + done * (self.strip_count - 1)

    def _interaction_renderer(self) -> Renderer:
        d = self.interaction_divisor
        found = self._interaction.get(d)
        if found is None:
            found = Renderer(max(1, self.width // d), max(1, self.height // d), ssaa=1,
                             share=self.still)
            self._interaction[d] = found
        return found

    def _adapt_divisor(self, ms: float) -> None:
        if not self._adapt:
            return
        i = INTERACTION_DIVISORS.index(self.interaction_divisor)
        if ms > INTERACTION_BUDGET_MS and i + 1 < len(INTERACTION_DIVISORS):
            self.interaction_divisor = INTERACTION_DIVISORS[i + 1]
        elif ms < INTERACTION_BUDGET_MS / 4 and i > 0:
            self.interaction_divisor = INTERACTION_DIVISORS[i - 1]

    def _upscale(self, small: np.ndarray) -> np.ndarray:
        """Nearest-neighbour enlargement of an interaction frame to the viewport size."""
        h, w = small.shape[:2]
        if (w, h) == (self.width, self.height):
            return small.copy()
        rows = (np.arange(self.height) * h) // self.height
        cols = (np.arange(self.width) * w) // self.width
        return small[rows][:, cols]

    def draw(self) -> np.ndarray:
        """Make the next frame; returns the image of the current AOV, (H, W, C) float32.
        After a change: one sample per pixel (at 1/d size); then one strip of the K x K image
        per call; once converged nothing is drawn again until the next change."""
        if self.converged:
            return self.image()
        start = _time.perf_counter()
        scene = self.scene()
        if self._strips_done is None or (self._image is None and self._preview is None):
            renderer = self._interaction_renderer()
            self._preview = self._split(
                lambda sc: renderer.render(sc, aovs=(self.aov,))[self.aov], scene)
            self._image = None  # made from the preview when first needed (image())
            self._strips_done = 0
            interaction = True
        else:
            renderer = self.still
            image = self.image()
            y0, y1 = self._strip_rows(self._strips_done)
            image[y0:y1] = self._split(
                lambda sc: renderer.render_rows(sc, y0, y1, aovs=(self.aov,))[self.aov], scene)
            self._strips_done += 1
            self._preview = None
            interaction = False
        self.last_renderer = renderer
        end = _time.perf_counter()
        ms = (end - start) * 1000.0
        if interaction:
            self._adapt_divisor(ms)
        st = self.stats
        st.frames += 1
        st.frame_ms.append(ms)
        (st.interaction_ms if interaction else st.refine_ms).append(ms)
        uploads = self.still.meshes.uploads + self.still.textures.uploads
        if st.uploads_first_frame is None:
            st.uploads_first_frame = uploads
        st.uploads = uploads - st.uploads_first_frame
        if self._pending_edit is not None:
            st.edit_to_frame_ms.append((end - self._pending_edit) * 1000.0)
            self._pending_edit = None
        return self._image if self._image is not None else self._preview

    @property
    def preview(self) -> np.ndarray | None:
        """The last interaction frame at its own (1/d) size while it is what is shown (the
        window enlarges it on the GPU); None once refinement has started."""
        return self._preview if self._image is None else None

    def add_present_ms(self, ms: float) -> None:
        """Count the window's display time of the last frame into its frame time."""
        st = self.stats
        if st.frame_ms:
            st.frame_ms[-1] += ms
            last = st.interaction_ms if self._strips_done == 0 else st.refine_ms
            if last:
                last[-1] += ms

    def _strip_rows(self, index: int) -> tuple[int, int]:
        n = self.strip_count
        return (index * self.height) // n, ((index + 1) * self.height) // n

    def converge(self, max_frames: int = 10_000) -> np.ndarray:
        """Draw until the K x K image is complete."""
        image = self.draw()
        for _ in range(max_frames):
            if self.converged:
                break
            image = self.draw()
        return image

    def image(self) -> np.ndarray:
        """The viewport image at full size (an interaction frame enlarged, nearest pixel)."""
        if self._image is None:
            if self._preview is None:
                self.draw()
            if self._image is None:
                self._image = self._upscale(self._preview)
        return self._image

    def screenshot(self, path: str | os.PathLike) -> None:
        """Write the viewport image (no UI) with render's writer and metadata (EXR: linear
        float with camera, time and settings; PNG: sRGB)."""
        scene = self.scene()
        source = str(Path(self.path).resolve())
        job = RenderJob(scene=source, scene_mtime_ns=scene_mtime_ns(source), width=self.width,
                        height=self.height, ssaa=self.ssaa, aovs=(self.aov,),
                        exposure=self.exposure, purposes=self.scene_source.purposes,
                        camera=self._camera_arg)
        camera = scene.camera.prim_path or ("<free camera>" if self.free else None)
        metadata = frame_metadata(job, camera, self.scene_source.purposes, self.time)
        metadata["usdsparkle:viewer"] = json.dumps(
            {"samples_per_pixel": self.samples_per_pixel, "free_camera": self.free is not None})
        images = {self.aov: self.image()}
        write_image(path, aov_pixels(images, self.aov, self.exposure), metadata=metadata,
                    world_to_camera=np.linalg.inv(scene.camera.camera_to_world))

    def stats_json(self) -> dict:
        """The `--stats` report (docs/viewer.md)."""
        def summary(values):
            ms = np.asarray(values or [0.0])
            return {"mean": float(ms.mean()), "p95": float(np.percentile(ms, 95)),
                    "max": float(ms.max()), "count": len(values)}

        drawn = self.last_renderer.stats

        return {
            "frames": self.stats.frames,
            "frame_ms": summary(self.stats.frame_ms),
            "interaction_frame_ms": summary(self.stats.interaction_ms),
            "refine_frame_ms": summary(self.stats.refine_ms),
            "interaction_divisor": self.interaction_divisor,
            "edit_to_frame_ms": [float(x) for x in self.stats.edit_to_frame_ms],
            "gpu_uploads_after_first_frame": int(self.stats.uploads),
            "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
            "scene": {"draws": drawn.draw_calls, "triangles": drawn.triangles,
                      "lights": drawn.lights_after_culling},  # what the last frame drew
        }

    def close(self) -> None:
        if self._listener is not None:
            self._listener.Revoke()
            self._listener = None
        for renderer in self._interaction.values():
            renderer.release()
        self.still.release()

