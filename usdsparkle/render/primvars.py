"""UsdPreviewSurface inputs fed per vertex by UsdPrimvarReader nodes: scene/primvar_inputs.py
(validate decides with it too), re-exported for the renderer's modules."""
from __future__ import annotations

from ..scene.primvar_inputs import (MAX_PRIMVAR_SLOTS, PRIMVAR_INPUTS,  # noqa: F401
                                    REST_POSE_MAX_SLOTS, as_input, constant_value, offsets,
                                    pack, primvar_layout, rest_pose_problem, slot_count)
