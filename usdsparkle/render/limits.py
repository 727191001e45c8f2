"""What the GL context can render: the render-target size limits, checked before anything is
allocated, so a too-large --resolution (or --ssaa multiple) gets a message instead of
"framebuffer is not complete"."""
from __future__ import annotations

import moderngl

# Read-back of a frame holds every sample as float32 on the GPU side and float64 while it is
# box-filtered: about 16 bytes per target plus 32 per sample. Above this estimate a frame
# would push a shared machine into swap; render it in tiles or at a lower --ssaa instead.
MAX_FRAME_BYTES = 8 * 2**30


def size_limits(ctx: moderngl.Context) -> dict[str, int]:
    """The context's limits on a render target's width and height, by GL name."""
    info = ctx.info
    viewport = info.get("GL_MAX_VIEWPORT_DIMS") or (0, 0)
    return {
        "GL_MAX_TEXTURE_SIZE": int(info.get("GL_MAX_TEXTURE_SIZE") or 0),
        "GL_MAX_RENDERBUFFER_SIZE": int(info.get("GL_MAX_RENDERBUFFER_SIZE") or 0),
        "GL_MAX_VIEWPORT_DIMS": int(min(viewport)),
        "GL_MAX_FRAMEBUFFER_WIDTH": int(info.get("GL_MAX_FRAMEBUFFER_WIDTH") or 0),
    }


def render_size_problem(ctx: moderngl.Context, width: int, height: int, ssaa: int,
                        targets: int = 1) -> str | None:
    """Why a width x height image at ssaa x ssaa samples cannot be rendered on `ctx` (None
    when it can): the sample grid, (width * ssaa) x (height * ssaa), must fit every GL size
    limit, and the frame's memory estimate MAX_FRAME_BYTES."""
    sample_w, sample_h = width * ssaa, height * ssaa
    for name, limit in size_limits(ctx).items():
        if limit and max(sample_w, sample_h) > limit:
            what = (f"{width}x{height} at --ssaa {ssaa} renders {sample_w}x{sample_h} samples"
                    if ssaa > 1 else f"{width}x{height}")
            return (f"{what}: above this GL context's {name} of {limit} "
                    f"(largest image at --ssaa {ssaa}: {limit // ssaa}x{limit // ssaa})")
    estimate = sample_w * sample_h * (16 * targets + 4 + 32)
    if estimate > MAX_FRAME_BYTES:
        return (f"{width}x{height} at --ssaa {ssaa} needs about {estimate / 2**30:.1f} GiB per "
                f"frame, more than the {MAX_FRAME_BYTES / 2**30:.0f} GiB this renderer allows; "
                f"lower the resolution or --ssaa")
    return None
