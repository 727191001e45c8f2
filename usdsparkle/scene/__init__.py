"""usdsparkle scene package: USD stage -> plain numpy scene arrays (see types.py).

The arrays (`types`) need no USD; the loader, which does, is imported on
first use of `StageScene`, `load_scene` or the purposes."""
from .errors import SceneError
from .types import CameraData, LightData, MaterialData, MeshItem, Scene, TextureRef

__all__ = ["SceneError", "StageScene", "load_scene", "PURPOSES", "DEFAULT_PURPOSES",
           "CameraData", "LightData", "MaterialData", "MeshItem", "Scene", "TextureRef"]

_FROM_LOADER = ("StageScene", "load_scene", "PURPOSES", "DEFAULT_PURPOSES")


def __getattr__(name: str):
    if name in _FROM_LOADER:
        from . import loader
        return getattr(loader, name)
    raise AttributeError(f"module 'usdsparkle.scene' has no attribute {name!r}")
