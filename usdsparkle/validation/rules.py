"""The catalogue of sparkle rules: name, doc, what they run on, and the function.

plugInfo.json declares the same validators to USD (a test keeps the two in step): `doc`,
`schemaTypes`, `isTimeDependent` and the keyword `UsdSparkleValidators`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from . import geometry_rules, mtlx_rules, render_rules, sparkle_rules, stage_rules
from .problems import PLUGIN_NAME, rule_name

KEYWORD = "UsdSparkleValidators"
SPARKLE_API_TYPE = "UsdSparkleSparkleMaterialAPI"  # TfType of SparkleMaterialAPI
GPRIM_TYPE = "UsdGeomGprim"


@dataclass(frozen=True)
class Rule:
    """One sparkle validator. `kind` is "prim" (fn(prim, timeRange)) or "stage"
    (fn(stage, timeRange)); prim rules run on prims of `schema_types`."""

    short_name: str
    kind: str
    doc: str
    function: Callable
    schema_types: tuple[str, ...] = ()
    time_dependent: bool = False

    @property
    def name(self) -> str:
        return rule_name(self.short_name)


RULES: tuple[Rule, ...] = (
    Rule("SparkleInputRange", "prim",
         "Every authored sparkle input, at every time sample and as default, is inside its "
         "valid range (scale > 0, jitter >= 0, roughness > 0, gridCount in 1..3, ...).",
         sparkle_rules.check_input_ranges, (SPARKLE_API_TYPE,), True),
    Rule("SparkleInputType", "prim",
         "Every authored sparkle input is declared with the schema's value type (float, int, "
         "color3f or token), not e.g. double or string.",
         sparkle_rules.check_input_types, (SPARKLE_API_TYPE,)),
    Rule("SparkleFlakesCoverEverything", "prim",
         "tau = size * scale^2 / 75000 stays below 1; at tau >= 1 every pixel sparkles and the "
         "glitter becomes a uniform sheen (warning).",
         sparkle_rules.check_flakes_cover_everything, (SPARKLE_API_TYPE,), True),
    Rule("SparkleInvisible", "prim",
         "Values that leave nothing to sparkle: intensity, peak, specular or colour 0, flakes "
         "too small to reach one pixel in a 4K frame, a fade shorter than 1 cm (warning; "
         "method = none turns the sparkle off on purpose).",
         sparkle_rules.check_invisible, (SPARKLE_API_TYPE,), True),
    Rule("SparkleOnNonMaterial", "prim",
         "SparkleMaterialAPI is applied only to Material prims; elsewhere it is ignored.",
         sparkle_rules.check_on_material, (SPARKLE_API_TYPE,)),
    Rule("SparkleGprimShadeable", "prim",
         "Gprims bound to a sparkle material (directly, by inheritance or through GeomSubsets) "
         "have faces, finite points and normals that are authored or can be computed.",
         geometry_rules.check_gprim_shadeable, (GPRIM_TYPE,), True),
    Rule("SparkleStageUnits", "stage",
         "A stage with sparkle materials authors metersPerUnit: the sparkle LOD assumes metres.",
         stage_rules.check_stage_units),
    Rule("SparkleUnknownInput", "prim",
         "Every authored inputs:sparkle:* attribute is a schema input; a misspelled one (e.g. "
         "inputs:sparkle:sclae) is ignored by the renderer.",
         sparkle_rules.check_unknown_inputs, (SPARKLE_API_TYPE,)),
    Rule("SparkleMethodAPI", "prim",
         "A material whose method has inputs of its own (deliot2023, hybrid, zirr2016, ...) "
         "has that method's applied API (SparkleDeliot2023API, ...) beside SparkleMaterialAPI "
         "(warning; older assets carry the inputs without it).",
         sparkle_rules.check_method_api, (SPARKLE_API_TYPE,), True),
    Rule("SparkleUnreadMethodInput", "prim",
         "No peer method's input is authored, and no peer method's API applied, on a "
         "material whose method does not read it (e.g. deliot:* on a multigrid material): "
         "the renderer ignores it (warning).",
         sparkle_rules.check_unread_method_inputs, (SPARKLE_API_TYPE,), True),
    Rule("RenderReadiness", "stage",
         "What usdsparkle render would drop, repair, refuse or turn into NaN/Inf pixels, in the "
         "renderer's words: skipped meshes and instancers, NaN points or normals, unreadable "
         "textures, unusable cameras, lights and sparkle values that overflow (renderer and "
         "host limits are info).",
         render_rules.check_render_readiness, ()),
    Rule("SparkleMaterialUnbound", "stage",
         "Every sparkle material is the target of some material binding on the stage (warning).",
         stage_rules.check_material_unbound),
    Rule("MaterialXNetworks", "stage",
         "MaterialX networks can be drawn as authored: referenced .mtlx files parse, every "
         "node has a nodedef in the MaterialX libraries, every image file exists and is not "
         "empty (.mtlx documents and UsdShade networks with ND_ shader ids).",
         mtlx_rules.check_materialx_networks),
)

# Problems found by the runner itself, before any validator can run.
READABLE_LAYER = rule_name("ReadableLayer")
READABLE_LAYER_DOC = ("Each file opens as a USD stage (exists, is USD, is not truncated); "
                      "otherwise it is reported and the other files are still validated.")

assert all(rule.name.startswith(PLUGIN_NAME + ":") for rule in RULES)
