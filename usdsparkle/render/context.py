"""The one headless OpenGL 4.5 context (moderngl standalone, EGL), created on first use."""
from __future__ import annotations

import moderngl

_CONTEXT: moderngl.Context | None = None


class GLUnavailable(RuntimeError):
    """No OpenGL 4.5 context could be created (no EGL driver)."""


def adopt_context(ctx: moderngl.Context) -> None:
    """Make an existing context (the viewer's window) the one every Renderer uses, so the
    window draws with the same renderer, shaders and caches as `usdsparkle render`."""
    global _CONTEXT
    if ctx.version_code < 450:
        raise GLUnavailable(f"the window's OpenGL context is {ctx.version_code}, 450 is needed")
    _CONTEXT = ctx


def gl_context() -> moderngl.Context:
    """The process-wide EGL context; created once and reused by every Renderer."""
    global _CONTEXT
    if _CONTEXT is None:
        try:
            ctx = moderngl.create_standalone_context(require=450, backend="egl")
        except Exception as exc:  # moderngl raises bare Exception subclasses from the loader
            raise GLUnavailable(f"cannot create an OpenGL 4.5 context through EGL: {exc}") from exc
        _CONTEXT = ctx
    return _CONTEXT
