"""Named sets of sparkle inputs (schema names -> values), for `usdsparkle author --preset`.

A preset is a starting point: `--set` values given with it override its entries, and inputs it
does not name keep their fallbacks. Presets name their source so that a look can be traced to
a paper or an authors' code (docs/methods.md).
"""
from __future__ import annotations

from types import MappingProxyType

from .params import SPEC_BY_NAME

PRESETS = MappingProxyType({
    # usdsparkle's defaults for the Deliot & Belcour method (params.py fallbacks).
    "deliot2023": MappingProxyType({"method": "deliot2023"}),
    # The constants of Deliot & Belcour's own code: microfacet roughness 0.005, log density 16
    # (per UV^2 there, per m^2 here), screen-space scale 1.5, density randomisation 2.
    "deliot2023-authors": MappingProxyType({
        "method": "deliot2023", "deliot:screenSpaceScale": 1.5,
        "deliot:logMicrofacetDensity": 16.0, "deliot:microfacetRoughness": 0.005,
        "deliot:densityRandomization": 2.0}),
    # The defaults of Zirr & Kaplanyan's shading code ("snow"): total roughness 0.6 (meso
    # sqrt(0.6^2 - mu^2) = 0.5998), microfacet roughness 0.0144, density 5e8 (per UV^2 there,
    # per m^2 here: ln 5e8 = 20.03), size variation 100, dynamic range 5e4. Their search cone
    # (0.01) is not implemented.
    "zirr2016-authors": MappingProxyType({
        "method": "zirr2016", "roughnessX": 0.5998, "roughnessY": 0.5998,
        "zirr:microRoughness": 0.0144, "zirr:logMicrodetailDensity": 20.03,
        "zirr:sizeVariation": 100.0, "zirr:dynamicRange": 5.0e4}),
    # Wang & Bowles 2016 as published: sparkle added whatever the lights.
    "wang2016-unlit": MappingProxyType({"method": "wang2016", "wang:lighting": "unlit"}),
    # The 2025 paper's Wang & Bowles baseline: lit by the Ward term like the multigrid model.
    "wang2016-ward": MappingProxyType({"method": "wang2016", "wang:lighting": "ward"}),
})


def preset_values(name: str) -> dict:
    """The inputs of preset `name` as a fresh dict (KeyError names the known presets)."""
    if name not in PRESETS:
        raise KeyError(f"unknown preset {name!r}; known: {', '.join(PRESETS)}")
    return dict(PRESETS[name])


# Every preset names real inputs with valid values.
assert all(SPEC_BY_NAME[k].check(v) is None for p in PRESETS.values() for k, v in p.items())
