"""Reading .mtlx files: a parse failure becomes an MtlxReadError naming the file and line."""
from __future__ import annotations

from pathlib import Path

import MaterialX as mx

from .library import new_document

_CHARACTER = "at character "


class MtlxReadError(Exception):
    """A .mtlx file that cannot be read; `file` and `line` (1-based, None when unknown)."""

    def __init__(self, message: str, file: str, line: int | None = None):
        self.file, self.line, self.reason = file, line, message
        where = f"{file}:{line}" if line else file
        super().__init__(f"{where}: {message}")


def _line_of_character(path: str, offset: int) -> int | None:
    try:
        text = Path(path).read_bytes()
    except OSError:
        return None
    return text[:max(offset, 0)].count(b"\n") + 1


def _xml_line(path: str) -> tuple[int | None, str | None]:
    """Line and message of the first XML error Python's parser finds (it reports lines,
    MaterialX's parser reports character offsets)."""
    import xml.etree.ElementTree as ET
    try:
        ET.parse(path)
    except ET.ParseError as exc:
        return exc.position[0], str(exc).split(":")[0]
    except OSError:
        return None, None
    return None, None


def read_document(path: str | Path) -> mx.Document:
    """The MaterialX document in `path` (XIncludes resolved relative to it), with the standard
    libraries as data library. Raises MtlxReadError for a missing or unparsable file."""
    path = str(path)
    doc = new_document()
    try:
        mx.readFromXmlFile(doc, path)
    except mx.ExceptionFileMissing:
        raise MtlxReadError("cannot open the file", path) from None
    except mx.ExceptionParseError as exc:
        text = str(exc)
        line, reason = _xml_line(path)
        if line is None and _CHARACTER in text:
            digits = text.split(_CHARACTER, 1)[1].split(")")[0]
            line = _line_of_character(path, int(digits)) if digits.isdigit() else None
        raise MtlxReadError(f"not a valid MaterialX document ({reason or text})", path,
                            line) from None
    except Exception as exc:  # MaterialX raises plain Exceptions for bad structure
        raise MtlxReadError(f"cannot read the document ({exc})", path) from None
    return doc
