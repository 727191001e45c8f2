"""Where the package's data files live: shaders, schema files and the validator plugin.

Installed, they sit inside the package (`usdsparkle/shaders`, `usdsparkle/schemas`, mapped
from the top-level `shaders/` and `schemas/` by pyproject.toml). Run from a source checkout
without installing, they are the top-level folders next to the package.
"""
from __future__ import annotations

from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parent


def _data_dir(name: str) -> Path:
    installed = _PACKAGE_DIR / name
    if installed.is_dir():
        return installed
    source = _PACKAGE_DIR.parent / name
    if source.is_dir():
        return source
    raise FileNotFoundError(f"usdsparkle data folder {name!r} is missing from {_PACKAGE_DIR}")


def shaders_dir() -> Path:
    """Folder of the GLSL sources."""
    return _data_dir("shaders")


def schemas_dir() -> Path:
    """Folder of schema.usda, generatedSchema.usda and the schema's plugInfo.json."""
    return _data_dir("schemas")


def validators_plugin_dir() -> Path:
    """Folder of the plugInfo.json that declares the sparkle UsdValidation validators."""
    return _PACKAGE_DIR / "validation"


def plugin_paths() -> list[str]:
    """Folders holding the package's plugInfo.json files (schema and validators)."""
    return [str(schemas_dir()), str(validators_plugin_dir())]
