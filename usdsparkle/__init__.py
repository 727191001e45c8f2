"""usdsparkle: real-time glitter and metallic-flake materials for USD pipelines.

Importing the package registers the SparkleMaterialAPI schema and the sparkle validators with
USD's plugin registry; it must happen before any other schema-registry use in the process.
It does so without loading USD itself (so `usdsparkle.core` and `usdsparkle.stiff_cases` stay
free of pxr): when pxr is not imported yet, the plugin folders go into PXR_PLUGINPATH_NAME,
which USD reads when its plugin registry starts; when it is, they are registered right away.
"""
import os as _os
import sys as _sys

from . import resources as _resources


def _register() -> None:
    if "pxr" in _sys.modules:  # USD is loaded: its registry may exist, register now
        from .plugin import register
        register()
        return
    current = _os.environ.get("PXR_PLUGINPATH_NAME")
    paths = _resources.plugin_paths()
    if current and all(p in current.split(_os.pathsep) for p in paths):
        return
    _os.environ["PXR_PLUGINPATH_NAME"] = _os.pathsep.join(paths + ([current] if current else []))


_register()

from .core.params import PARAMETERS, SparkleParams  # noqa: E402

__version__ = "0.1.0"

__all__ = ["PARAMETERS", "SparkleParams", "apply_sparkle", "has_sparkle", "read_sparkle_params",
           "__version__"]


def __getattr__(name: str):
    """The authoring helpers load USD: imported on first use."""
    if name in ("apply_sparkle", "has_sparkle", "read_sparkle_params"):
        from . import material
        return getattr(material, name)
    raise AttributeError(f"module 'usdsparkle' has no attribute {name!r}")
