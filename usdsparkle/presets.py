"""Named sets of sparkle inputs (schema names -> values), for `usdsparkle author --preset`.

A preset is a starting point: `--set` values given with it override its entries, and inputs it
does not name keep their fallbacks. Presets name their source so that a look can be traced to
a paper or an authors' code (docs/methods.md).
"""
from __future__ import annotations

from types import MappingProxyType

from .core import methods
from .core.params import SPEC_BY_NAME

# Each method's presets live in its registry record (core/methods.py), in registry order.
PRESETS = MappingProxyType({name: values for method in methods.all_methods()
                            for name, values in method.presets.items()})


def preset_values(name: str) -> dict:
    """The inputs of preset `name` as a fresh dict (KeyError names the known presets)."""
    if name not in PRESETS:
        raise KeyError(f"unknown preset {name!r}; known: {', '.join(PRESETS)}")
    return dict(PRESETS[name])


# Every preset names real inputs with valid values.
assert all(SPEC_BY_NAME[k].check(v) is None for p in PRESETS.values() for k, v in p.items())
