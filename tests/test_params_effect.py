"""No sparkle input is decorative: changing any one of them changes the rendered sparkle."""
from __future__ import annotations

import numpy as np
import pytest

from usdsparkle.core.params import METHODS, PARAMETERS, ParamSpec, SparkleParams
from usdsparkle.stiff_cases import plane_scene


def _other_value(spec: ParamSpec, value):
    """A valid value different from `value`."""
    if spec.usd_type == "token":
        return next(t for t in spec.tokens if t != value)
    if spec.usd_type == "color3f":
        return (1.0, 0.5, 0.25)
    if spec.usd_type == "int":
        new = value + 1
        return new if spec.maximum is None or new <= spec.maximum else value - 1
    new = value * 2.0 if value else 1.0
    if spec.maximum is not None and new > spec.maximum:
        new = (value + (spec.minimum or 0.0)) / 2.0 if value else spec.maximum
    return new


def _base_for(spec: ParamSpec) -> SparkleParams:
    """Params under which `spec` has something to act on."""
    base = SparkleParams(seed_count=2, grid_count=2)
    prefix = spec.name.split(":")[0] if ":" in spec.name else None
    if prefix is not None:  # a method's own input acts only under that method
        method = next(m for m in METHODS if m.startswith(prefix))
        base = base.replace(method=method)
    if spec.name == "colorVariation":
        return base
    if spec.name == "roughnessY" or spec.name == "roughnessX":
        return base.replace(roughness_x=0.3, roughness_y=0.6)
    return base


@pytest.fixture(scope="module")
def renderer():
    from usdsparkle.render.renderer import Renderer
    # 256x192, not smaller: at 64x48 the default quality's footprint puts every grid
    # instance at weight 0 on this plane, and the inputs that act on the point samples
    # only (noise density, colour variation, space) leave its expected value unchanged
    return Renderer(256, 192)


@pytest.mark.parametrize("spec", PARAMETERS, ids=[p.name for p in PARAMETERS])
def test_changing_the_input_changes_the_render(renderer, spec):
    base = _base_for(spec)
    changed = base.replace(**{spec.field: _other_value(spec, getattr(base, spec.field))})
    # An offset plane so that object and world space differ; a light off to the side so the
    # Ward lobe's anisotropy shows.
    kw = dict(offset=(3.7, 0.0, -1.3), light_pos=(1.5, 2.5, -1.0))
    a = renderer.render(plane_scene(base, **kw), aovs=("sparkle",))["sparkle"]
    b = renderer.render(plane_scene(changed, **kw), aovs=("sparkle",))["sparkle"]
    assert np.abs(a - b).max() > 1e-3, f"{spec.name}: {getattr(base, spec.field)!r} -> " \
                                        f"{getattr(changed, spec.field)!r} did not change the image"
