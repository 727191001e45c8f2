"""Reading .mtlx files: a parse failure becomes an MtlxReadError naming the file and line."""
from __future__ import annotations

import re
from pathlib import Path
from xml.parsers import expat

import MaterialX as mx

from .library import new_document

# MaterialX's parse error: the file (the document, or one it XIncludes) and a character offset.
_PARSE_ERROR = re.compile(r"XML parse error in (.+) \((.*) at character (\d+)\)")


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
    """Line and message of the first XML error expat finds (MaterialX's parser reports
    character offsets). Without namespace processing: MaterialX writes `xi:include` with no
    xmlns declaration, which a namespace-aware parser refuses as an unbound prefix."""
    parser = expat.ParserCreate()
    try:
        parser.Parse(Path(path).read_bytes(), True)
    except expat.ExpatError as exc:
        return exc.lineno, expat.ErrorString(exc.code)
    except OSError:
        pass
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
        found = _PARSE_ERROR.search(str(exc))
        file = found.group(1) if found else path  # the XIncluded file the error is in
        line, reason = _xml_line(file)
        if line is None and found:
            line = _line_of_character(file, int(found.group(3)))
        raise MtlxReadError(f"not a valid MaterialX document ({reason or exc})", file,
                            line) from None
    except Exception as exc:  # MaterialX raises plain Exceptions for bad structure
        raise MtlxReadError(f"cannot read the document ({exc})", path) from None
    return doc
