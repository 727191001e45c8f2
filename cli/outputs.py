"""Checks shared by the commands that write files: output folders are never created unless
the user asks (`--mkdir`), so a typo in -o cannot silently create a tree at the wrong place."""
from __future__ import annotations

from pathlib import Path

from .errors import InputError


def ensure_parent(path: str | Path, option: str, mkdir: bool) -> None:
    """Make sure `path`'s folder exists: create it with `mkdir`, else refuse with exit 2."""
    parent = Path(path).parent
    if parent.is_dir():
        return
    if parent.exists():
        raise InputError(f"{option} {path}: {parent} is not a folder")
    if not mkdir:
        raise InputError(f"{option} {path}: the folder {parent} does not exist (pass --mkdir "
                         "to create it)")
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{option} {path}: cannot create {parent} ({exc.strerror or exc})"
                         ) from None
