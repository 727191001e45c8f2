"""The MaterialX data libraries: the standard ones of the `materialx` package plus the
project's own node library (`usdsparkle/mtlx/nodelib`), loaded once per process.

Every document this package reads or builds gets this library as its data library, so
`node.getNodeDef()` finds the standard nodedefs and `ND_usdsparkle_sparkle_bsdf`.
"""
from __future__ import annotations

import functools
from pathlib import Path

import MaterialX as mx

NODELIB_DIR = Path(__file__).resolve().parent / "nodelib"


def nodelib_dir() -> Path:
    """The folder of the sparkle node library (for MaterialXView --library and
    PXR_MTLX_PLUGIN_SEARCH_PATHS)."""
    return NODELIB_DIR


def search_path() -> mx.FileSearchPath:
    """Where MaterialX looks for library documents and genglsl source files."""
    path = mx.getDefaultDataSearchPath()
    path.append(mx.FilePath(str(NODELIB_DIR)))
    return path


@functools.lru_cache(maxsize=1)
def standard_library() -> mx.Document:
    """The standard libraries plus the sparkle node library, as one library document."""
    lib = mx.createDocument()
    mx.loadLibraries(mx.getDefaultDataLibraryFolders(), mx.getDefaultDataSearchPath(), lib)
    for file in sorted(NODELIB_DIR.rglob("*.mtlx")):
        mx.loadLibrary(mx.FilePath(str(file)), lib)
    return lib


def new_document() -> mx.Document:
    """An empty document whose data library is `standard_library()`."""
    doc = mx.createDocument()
    doc.setDataLibrary(standard_library())
    return doc


def node_def(name: str):
    """The library nodedef called `name` (e.g. ND_standard_surface_surfaceshader) or None."""
    return standard_library().getNodeDef(name)
