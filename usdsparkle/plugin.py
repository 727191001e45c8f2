"""Registers the SparkleMaterialAPI schema and the sparkle validators with USD's plugin system.

Both must be registered before USD builds its schema registry or validation registry (the
first typed-prim definition or `Usd.SchemaRegistry` query builds the schema registry): plugins
registered later are seen as types but their schemas stay invalid. `import usdsparkle` calls
`register()` first thing, so importing the package before any other USD work is enough.

For other USD tools (usdview, Houdini, a source-built usdchecker) point the plugin path at the
installed folders, e.g. `export PXR_PLUGINPATH_NAME=$(usdsparkle plugin-path)`.
"""
from __future__ import annotations

import os

from pxr import Plug, Usd

from . import resources
from .core import methods

SCHEMA_NAME = methods.MATERIAL_API


def type_name(api: str) -> str:
    """The TfType name of one of the package's applied APIs (what validators' schemaTypes
    name)."""
    return "UsdSparkle" + api

_registered = False


plugin_paths = resources.plugin_paths


def register() -> None:
    """Register the schema and validator plugins once per process."""
    global _registered
    if _registered:
        return
    Plug.Registry().RegisterPlugins(plugin_paths())
    _registered = True


def schema_is_valid() -> bool:
    """True when the registry knows SparkleMaterialAPI and every method's API as applied API
    schemas with their properties (False means they were registered too late, after the schema
    registry existed)."""
    registry = Usd.SchemaRegistry()
    for api in (SCHEMA_NAME,) + tuple(m.api for m in methods.method_apis()):
        definition = registry.FindAppliedAPIPrimDefinition(api)
        if definition is None or not definition.GetPropertyNames():
            return False
    return True


def pluginpath_env() -> str:
    """The value to put in PXR_PLUGINPATH_NAME for other USD applications."""
    return os.pathsep.join(plugin_paths())
