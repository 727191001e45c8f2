"""Writing a program's uniforms: the one writer of the surface draws, the point harness and the
MaterialX draws, and the record of what each program was given (the unwritten-uniform check
of renderer.py's CHECK_UNIFORMS_ENV)."""
from __future__ import annotations

import moderngl
import numpy as np

written: dict[int, set[str]] = {}  # program.glo -> uniform names written since the last reset

# The bytes a uniform was last given, kept on the moderngl.Uniform itself: a program keeps its
# uniform values between draws, so a write of the same bytes is skipped (the GL state is the
# same bit for bit), and a released or recompiled program's new Uniform objects start empty.
_GIVEN = "_usdsparkle_given"


class UnwrittenUniformError(RuntimeError):
    """A program declares (active) uniforms that the renderer never wrote."""


def unwritten_uniforms(program: moderngl.Program) -> list[str]:
    """The active uniforms of `program` not written since `written` was reset for it."""
    done = written.get(program.glo, set())
    return sorted(name for name in program
                  if isinstance(program[name], moderngl.Uniform) and name not in done)


def write_uniform(program: moderngl.Program, name: str, value, dtype: str = "f4") -> None:
    """Set a uniform if the program has it (unused ones are optimised away), padding or
    trimming arrays to the active length; recorded in `written` either way. Only this writer
    may set a uniform it writes (a direct Uniform.write would leave its record stale)."""
    written.setdefault(program.glo, set()).add(name)
    uniform = program.get(name, None)
    if uniform is None:
        return
    arr = np.asarray(value, dtype=dtype).ravel()
    n = uniform.array_length * uniform.dimension
    if arr.size < n:
        arr = np.concatenate([arr, np.zeros(n - arr.size, dtype)])
    data = arr[:n].tobytes()
    if getattr(uniform, _GIVEN, None) == data:
        return
    uniform.write(data)
    setattr(uniform, _GIVEN, data)
