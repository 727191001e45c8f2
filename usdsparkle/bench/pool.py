"""Renderers shared by the parts of one scene's bench, keyed by what makes them differ."""
from __future__ import annotations

from ..render.renderer import Renderer


class RendererPool:
    """One Renderer per (size, ssaa, method, noise, uber, light settings, materialx, tag),
    made on first use; `release()` frees them all (moderngl does not free GL objects on
    garbage collection). `light_cutoff`, `light_merge`: the pool's defaults (None: the Renderer's)."""

    def __init__(self, light_cutoff: float | None = None, light_merge: float | None = None
                 ) -> None:
        self._renderers: dict[tuple, Renderer] = {}
        self.light_cutoff = light_cutoff
        self.light_merge = light_merge

    def get(self, width: int, height: int, *, ssaa: int = 1, method: str | None = None,
            noise: str = "runtime", uber: bool = False, tag: str = "",
            light_cutoff: float | None = None, zero_weight_skip: bool = True,
            light_merge: float | None = None, light_tiles: bool = True,
            materialx: bool = True, deferred_lights: bool = True) -> Renderer:
        """The pool's renderer for these settings; `tag` keeps apart renderers whose stats
        must not mix (two timing variants with the same settings)."""
        cutoff = light_cutoff if light_cutoff is not None else self.light_cutoff
        light_merge = light_merge if light_merge is not None else self.light_merge
        key = (width, height, ssaa, method, noise, uber, cutoff, zero_weight_skip, light_merge,
               light_tiles, materialx, deferred_lights, tag)
        found = self._renderers.get(key)
        if found is None:
            extra = {} if cutoff is None else {"light_cutoff": cutoff}
            if not zero_weight_skip:
                extra["zero_weight_skip"] = False
            if light_merge is not None:
                extra["light_merge"] = light_merge
            if not light_tiles:
                extra["light_tiles"] = False
            if not materialx:
                extra["materialx"] = False
            if not deferred_lights:
                extra["deferred_lights"] = False
            found = Renderer(width, height, ssaa=ssaa, method_override=method, uber=uber,
                             noise=noise, **extra)
            self._renderers[key] = found
        return found

    def release(self) -> None:
        for renderer in self._renderers.values():
            renderer.release()
        self._renderers.clear()

    def __enter__(self) -> "RendererPool":
        return self

    def __exit__(self, *exc) -> None:
        self.release()
