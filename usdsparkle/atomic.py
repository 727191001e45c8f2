"""Atomic file output: write to a temporary file in the target's folder, then rename.

An interrupted or failed write never leaves a truncated file under the target name, and the
previous content stays intact until the rename.
"""
from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from pathlib import Path
from typing import Iterator

from pxr import Sdf


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path with the target's extension; rename it onto `target` when the
    block succeeds, remove it when the block raises.

    The target's folder must exist: no caller may create folders as a side effect (a typo in an
    output path would silently grow a tree, even at the filesystem root). The commands create
    them only when asked (`--mkdir`, cli/outputs.py)."""
    target = Path(target)
    if not target.parent.is_dir():
        raise FileNotFoundError(errno.ENOENT, f"the folder {target.parent} does not exist",
                                str(target))
    fd, tmp = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=f".tmp{target.suffix}",
                               dir=target.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        if target.exists():
            # Keep the permissions of the file being replaced.
            os.chmod(tmp_path, target.stat().st_mode & 0o7777)
        else:
            os.chmod(tmp_path, 0o666 & ~_umask())
        os.replace(tmp_path, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


EDITABLE_LAYER_SUFFIXES = (".usda", ".usdc", ".usd")


def editable_layer_problem(path: str | os.PathLike) -> str | None:
    """Why the layer file at `path` cannot be edited in place (None when it can): only plain
    .usda/.usdc/.usd layers are written; a .usdz package is read-only."""
    suffix = Path(path).suffix.lower()
    if suffix in EDITABLE_LAYER_SUFFIXES:
        return None
    return ("can only edit .usda, .usdc or .usd layers"
            + (" (a .usdz package is read-only)" if suffix == ".usdz" else ""))


def save_layer_atomically(layer: Sdf.Layer) -> None:
    """Save `layer` to its own file through a temporary file and a rename.

    The layer's file format and format arguments (usda/usdc for `.usd`) are kept. A layer that
    cannot be edited in place (editable_layer_problem) raises OSError and nothing is written.
    """
    target = Path(layer.realPath)
    problem = editable_layer_problem(target) if layer.realPath else "the layer has no file"
    if problem:
        raise OSError(f"{layer.realPath or layer.identifier}: {problem}")
    args = dict(layer.GetFileFormatArguments())
    if target.suffix == ".usd" and "format" not in args:
        # A .usd file keeps the encoding it had: crate files start with "PXR-USDC".
        with open(target, "rb") as f:
            args["format"] = "usdc" if f.read(8) == b"PXR-USDC" else "usda"
    with atomic_path(target) as tmp:
        if not layer.Export(str(tmp), "", args):
            raise OSError(f"could not write {target}")
