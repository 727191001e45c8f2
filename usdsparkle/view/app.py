"""The viewer's window: moderngl-window (GLFW) and Dear ImGui (imgui-bundle), the `view` extra.

Only UI lives here: every widget, key and mouse drag calls a `ViewerSession` method (the same
ones `--script` steps call). The renderer draws into its own float targets with the window's
GL context (`adopt_context`); the image is shown through shaders/view_display.*.glsl.

Mouse (usdview's conventions, with or without Alt): left drag tumbles, middle drag pans,
right drag dollies, the wheel dollies. Keys: F frames all, Ctrl+Z undoes, Ctrl+Shift+Z redoes,
Ctrl+S saves, Space plays or pauses, Escape quits.
"""
from __future__ import annotations

import math
import time as _time
from pathlib import Path

import moderngl
import numpy as np

from ..core.params import METHODS, PARAMETERS, QUALITIES
from ..render.context import adopt_context
from ..render.variants import compile_program
from .session import AOVS, EditError, ViewerSession

PANEL_WIDTH = 380
DIVIDER_GRAB_PIXELS = 4
TUMBLE_DEGREES_PER_PIXEL = 0.25
DOLLY_PER_PIXEL = 0.005      # right drag: distance x exp(-0.005 per pixel)
DOLLY_PER_WHEEL_STEP = 0.9


def missing_extra() -> str | None:
    """None when the viewer's packages import, else what is missing."""
    try:
        import imgui_bundle  # noqa: F401
        import moderngl_window  # noqa: F401
        from moderngl_window.integrations import imgui_bundle as _  # noqa: F401
    except ImportError as exc:
        return str(exc)
    return None


class ViewerWindow:
    """A GLFW window whose context becomes the renderer's; `attach(session)` after the
    session is made (the session's renderers need the context first)."""

    def __init__(self, width: int, height: int, title: str = "usdsparkle view"):
        import moderngl_window
        from imgui_bundle import imgui
        from moderngl_window.integrations.imgui_bundle import ModernglWindowRenderer

        cls = moderngl_window.get_local_window_cls("glfw")
        self.viewport_size = (width, height)
        self.wnd = cls(title=title, gl_version=(4, 5), size=(width + PANEL_WIDTH, height),
                       resizable=False, vsync=False)
        moderngl_window.activate_context(window=self.wnd)
        self.ctx: moderngl.Context = self.wnd.ctx
        adopt_context(self.ctx)
        self.title = title
        self.imgui = imgui
        imgui.create_context()
        self.gui = ModernglWindowRenderer(self.wnd)
        self.session: ViewerSession | None = None
        self._display = {}
        self._texture: moderngl.Texture | None = None
        self._textures: dict[tuple[int, int], moderngl.Texture] = {}
        self._buttons = set()
        self._playing = False
        self._last_tick = _time.perf_counter()
        self._last_poll = 0.0
        self._status = ""
        self._material_index = 0
        self._presented_frames = -1
        self._press_at, self._dragged, self._moving_divider = (0, 0), False, False
        self._picked = None
        self.wnd.key_event_func = self._on_key
        self.wnd.mouse_drag_event_func = self._on_drag
        self.wnd.mouse_press_event_func = self._on_press
        self.wnd.mouse_release_event_func = self._on_release
        self.wnd.mouse_scroll_event_func = self._on_scroll
        self.wnd.mouse_position_event_func = self.gui.mouse_position_event
        self.wnd.unicode_char_entered_func = self.gui.unicode_char_entered

    def attach(self, session: ViewerSession) -> None:
        self.session = session
        if session.messages:
            self._status = session.messages[-1]

    # -- events (UI -> session) ------------------------------------------------------------
    def _in_viewport(self, x: float) -> bool:
        return x < self.viewport_size[0]

    def _on_press(self, x, y, button):
        self.gui.mouse_press_event(x, y, button)
        if self._in_viewport(x) and not self.imgui.get_io().want_capture_mouse:
            self._buttons.add(button)
            self._press_at, self._dragged = (x, y), False
            s = self.session
            near_divider = s.compare is not None and \
                abs(x - s.divider * self.viewport_size[0]) <= DIVIDER_GRAB_PIXELS
            self._moving_divider = near_divider and button == self.wnd.mouse.left

    def _on_release(self, x, y, button):
        self.gui.mouse_release_event(x, y, button)
        clicked = button in self._buttons and not self._dragged
        self._buttons.discard(button)
        if clicked and button == self.wnd.mouse.left and not self._moving_divider:
            self._pick(int(x), int(y))
        self._moving_divider = False

    def _pick(self, x: int, y: int) -> None:
        self._picked = self.session.pick(x, y)
        self._status = "" if self._picked is not None else f"pixel {x}, {y}: background"

    def _on_drag(self, x, y, dx, dy):
        self.gui.mouse_drag_event(x, y, dx, dy)
        mouse = self.wnd.mouse
        self._dragged = self._dragged or bool(dx or dy)
        if self._moving_divider:
            s = self.session
            s.set_compare(*s.compare, divider=x / self.viewport_size[0])
        elif mouse.left in self._buttons:
            self.session.orbit(dx * TUMBLE_DEGREES_PER_PIXEL, dy * TUMBLE_DEGREES_PER_PIXEL)
        elif mouse.middle in self._buttons:
            self.session.pan(dx, dy)
        elif mouse.right in self._buttons:
            self.session.dolly(math.exp(-(dx + dy) * DOLLY_PER_PIXEL))

    def _on_scroll(self, x_offset, y_offset):
        self.gui.mouse_scroll_event(x_offset, y_offset)
        if not self.imgui.get_io().want_capture_mouse and y_offset:
            self.session.dolly(DOLLY_PER_WHEEL_STEP ** y_offset)

    def _on_key(self, key, action, modifiers):
        self.gui.key_event(key, action, modifiers)
        keys = self.wnd.keys
        if action != keys.ACTION_PRESS or self.imgui.get_io().want_text_input:
            return
        if key == keys.Z and modifiers.ctrl:
            done = self.session.redo() if modifiers.shift else self.session.undo()
            self._status = ("nothing to " + ("redo" if modifiers.shift else "undo")) if done is None \
                else f"{'redid' if modifiers.shift else 'undid'} {done.material}.{done.name}"
        elif key == keys.S and modifiers.ctrl:
            self._save()
        elif key == keys.F:
            self.session.frame_all()
        elif key == keys.SPACE:
            self._playing = not self._playing
        elif key == keys.ESCAPE:
            self.wnd.close()

    def _save(self) -> None:
        try:
            saved = self.session.save()
            self._status = (f"saved {self.session.layer.realPath}" if saved
                            else "nothing to save")
        except OSError as exc:
            self._status = f"not saved: {exc}"

    # -- frames ----------------------------------------------------------------------------
    def _texture_of(self, width: int, height: int) -> moderngl.Texture:
        """The display texture of that size (interaction frames are smaller; linear filtering
        enlarges them)."""
        tex = self._textures.get((width, height))
        if tex is None:
            tex = self._textures[(width, height)] = self.ctx.texture((width, height), 4, dtype="f4")
            full = (width, height) == self.viewport_size  # shown 1:1, texel for pixel
            tex.filter = (moderngl.NEAREST,) * 2 if full else (moderngl.LINEAR,) * 2
        return tex

    def _program(self, aov: str):
        kind = "normal" if aov == "normal" else ("depth" if aov == "depth" else "color")
        if kind not in self._display:
            compiled = compile_program(self.ctx, "view_display.vert.glsl", "view_display.frag.glsl",
                                       {"AOV_NORMAL": int(kind == "normal"),
                                        "AOV_DEPTH": int(kind == "depth")})
            self._display[kind] = (compiled.program,
                                   self.ctx.vertex_array(compiled.program, []))
        return self._display[kind]

    def present(self) -> None:
        """Show the session's current image with the UI and swap buffers (events are polled)."""
        s = self.session
        start = _time.perf_counter()
        if s.stats.frames == 0:
            s.draw()
        image = s.preview if s.preview is not None else s.image()
        fresh = s.stats.frames != self._presented_frames
        if fresh:  # a new image: upload it (a converged still view is not uploaded again)
            data = np.ascontiguousarray(image[::-1], np.float32)
            if data.shape[2] == 1:
                data = np.repeat(data, 4, axis=2)
            elif data.shape[2] == 3:
                data = np.concatenate([data, np.ones_like(data[..., :1])], axis=2)
            self._texture = self._texture_of(data.shape[1], data.shape[0])
            self._texture.write(data.tobytes())
        self.wnd.use()
        self.ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE | moderngl.BLEND)
        self.wnd.fbo.clear(0.1, 0.1, 0.1, 1.0)
        w, h = self.viewport_size
        self.wnd.fbo.viewport = (0, 0, w, h)
        program, vao = self._program(s.aov)
        self._texture.use(0)
        program["u_image"].value = 0
        if "u_exposureScale" in program:
            program["u_exposureScale"].value = 2.0 ** s.exposure
        if "u_depthMax" in program:
            program["u_depthMax"].value = float(max(image[..., 0].max(), 1e-6))
        if "u_dividerX" in program:
            program["u_dividerX"].value = (s.divider * w) if s.compare is not None else -1.0
        vao.render(moderngl.TRIANGLES, vertices=3)
        self.wnd.fbo.viewport = (0, 0, *self.wnd.buffer_size)
        self._ui()
        self.wnd.swap_buffers()
        if fresh:
            s.add_present_ms((_time.perf_counter() - start) * 1000.0)
            self._presented_frames = s.stats.frames

    def window_screenshot(self, path) -> None:
        """Write what the window shows (viewport and panel) as an 8-bit sRGB PNG."""
        import OpenImageIO as oiio

        from ..atomic import atomic_path

        w, h = self.wnd.buffer_size
        data = np.frombuffer(self.wnd.fbo.read(viewport=(0, 0, w, h), components=3),
                             np.uint8).reshape(h, w, 3)[::-1]
        spec = oiio.ImageSpec(w, h, 3, oiio.UINT8)
        with atomic_path(path) as tmp:
            out = oiio.ImageOutput.create(str(tmp))
            if out is None or not out.open(str(tmp), spec) or not out.write_image(
                    np.ascontiguousarray(data)):
                raise OSError(f"{path}: cannot write the window image ({oiio.geterror()})")
            out.close()

    def tick(self) -> None:
        """One interactive frame: live link, playback, refinement, then present."""
        s = self.session
        now = _time.perf_counter()
        if now - self._last_poll > 0.25:
            for path in s.poll_files():
                self._status = f"reloaded {path}"
            self._last_poll = now
        if self._playing:
            start, end = s.scene_source.frame_range
            t = s.time + (now - self._last_tick) * s.scene_source.time_codes_per_second
            s.set_time(start + (t - start) % max(end - start, 1e-9) if end > start else start)
        self._last_tick = now
        s.draw()
        self.present()

    def run(self) -> None:
        while not self.wnd.is_closing:
            self.tick()
            if self.session.converged and not self._playing:
                _time.sleep(0.01)  # idle: nothing to refine

    def close(self) -> None:
        self.gui.shutdown()
        self.wnd.destroy()

    # -- the panel -------------------------------------------------------------------------
    def _ui(self) -> None:
        imgui, s = self.imgui, self.session
        imgui.new_frame()
        w, h = self.viewport_size
        imgui.set_next_window_pos((w, 0))
        imgui.set_next_window_size((PANEL_WIDTH, h))
        imgui.begin("usdsparkle", flags=imgui.WindowFlags_.no_move | imgui.WindowFlags_.no_resize
                    | imgui.WindowFlags_.no_collapse)
        stats = s.last_renderer.stats
        imgui.text(f"{Path(s.path).name}{' *' if s.dirty else ''}  (edits: "
                   f"{Path(s.layer.realPath or s.layer.identifier).name})")
        if imgui.is_item_hovered():
            imgui.set_tooltip(f"{s.path}\nedit target {s.layer.identifier}"
                              + ("\n* unsaved edits (Ctrl+S saves)" if s.dirty else ""))
        imgui.text(f"frame {s.stats.frame_ms[-1] if s.stats.frame_ms else 0:.0f} ms  "
                   f"samples {s.samples_per_pixel:.1f}/{s.ssaa * s.ssaa}")
        imgui.text(f"triangles {stats.triangles}  draws {stats.draw_calls}  "
                   f"lights {stats.lights_after_culling}")
        imgui.text(f"interaction frames at 1/{s.interaction_divisor} size")
        self._camera_ui()
        self._time_ui()
        changed, index = imgui.combo("AOV", AOVS.index(s.aov), list(AOVS))
        if changed:
            s.set_aov(AOVS[index])
        changed, exposure = imgui.slider_float("exposure", s.exposure, -8.0, 8.0)
        if changed:
            s.exposure = exposure
        self._compare_ui()
        self._pick_ui()
        imgui.separator()
        self._material_ui()
        if self._status:
            imgui.separator()
            imgui.text_wrapped(self._status)
        imgui.end()
        imgui.render()
        self.gui.render(imgui.get_draw_data())

    def _compare_ui(self) -> None:
        imgui, s = self.imgui, self.session
        kinds = ["off", "method", "quality"]
        current = 0 if s.compare is None else kinds.index(s.compare[0])
        changed, index = imgui.combo("compare", current, kinds)
        if changed:
            kind = None if index == 0 else kinds[index]
            value = None if kind is None else (METHODS if kind == "method" else QUALITIES)[0]
            s.set_compare(kind, value, s.divider)
        if s.compare is not None:
            choices = list(METHODS if s.compare[0] == "method" else QUALITIES)
            changed, index = imgui.combo("right side", choices.index(s.compare[1]), choices)
            if changed:
                s.set_compare(s.compare[0], choices[index], s.divider)
            imgui.text_wrapped("left: as authored; drag the divider in the view")

    def _pick_ui(self) -> None:
        imgui, p = self.imgui, self._picked
        if p is None:
            imgui.text("click the view to pick a prim")
            return
        imgui.text_wrapped(f"prim {p.prim_path}\nmaterial {p.material or '(none)'}\n"
                           f"method {p.method}\nvariant {p.variant}")
        if imgui.button("frame picked"):
            self.session.frame_box(p.bounds)

    def _camera_ui(self) -> None:
        imgui, s = self.imgui, self.session
        names = ["free camera" if s.free is not None else "stage camera (as opened)"] + s.cameras()
        changed, index = imgui.combo("camera", 0, names)
        if changed and index > 0:
            try:
                s.use_stage_camera(names[index])
            except EditError as exc:
                self._status = str(exc)

    def _time_ui(self) -> None:
        imgui, s = self.imgui, self.session
        start, end = s.scene_source.frame_range
        if imgui.button("pause" if self._playing else "play"):
            self._playing = not self._playing
        imgui.same_line()
        if end > start:
            changed, t = imgui.slider_float("time", s.time, start, end)
            if changed:
                s.set_time(t)
        else:
            imgui.text(f"time {s.time:g} (the stage has one time code)")

    def _material_ui(self) -> None:
        imgui, s = self.imgui, self.session
        materials = s.sparkle_materials()
        if not materials:
            imgui.text_wrapped("No material on this stage has SparkleMaterialAPI.")
            return
        self._material_index = min(self._material_index, len(materials) - 1)
        _, self._material_index = imgui.combo("material", self._material_index, materials)
        path = materials[self._material_index]
        shown = set(s.method_inputs(path))  # the paper's inputs and the method's own
        for spec in (spec for spec in PARAMETERS if spec.name in shown):
            value = s.input_value(path, spec.name)
            label = spec.name + (" (t)" if s.is_time_sampled(path, spec.name) else "")
            changed, new = self._widget(spec, label, value)
            if imgui.is_item_hovered():
                imgui.set_tooltip(spec.doc + f"\nvalid: {spec.range_text()}"
                                  + ("\ntime-sampled: edits author a sample at the current time"
                                     if " (t)" in label else ""))
            if changed:
                try:
                    s.set_input(path, spec.name, new, coalesce=not imgui.is_item_activated())
                    self._status = ""
                except EditError as exc:
                    self._status = f"refused: {exc}"

    def _widget(self, spec, label, value):
        imgui = self.imgui
        if spec.usd_type == "token":
            tokens = list(spec.tokens)
            changed, index = imgui.combo(label, tokens.index(value) if value in tokens else 0,
                                         tokens)
            return changed, tokens[index]
        if spec.usd_type == "color3f":
            changed, colour = imgui.color_edit3(label, list(value),
                                                imgui.ColorEditFlags_.float | imgui.ColorEditFlags_.hdr)
            return changed, tuple(float(c) for c in colour)
        if spec.usd_type == "int":
            lo = int(spec.minimum) if spec.minimum is not None else -(2**31)
            hi = int(spec.maximum) if spec.maximum is not None else 2**31 - 1
            changed, new = imgui.drag_int(label, int(value), 0.1, lo, min(hi, 2**31 - 1))
            return changed, new
        lo = spec.minimum if spec.minimum is not None else -1e9
        hi = spec.maximum if spec.maximum is not None else 1e9
        speed = max(abs(float(value)) * 0.005, 1e-4)
        changed, new = imgui.drag_float(label, float(value), speed, lo, hi, "%.4g")
        return changed, new
