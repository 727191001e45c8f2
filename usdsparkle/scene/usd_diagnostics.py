"""USD's own C++ warnings, caught and turned into the project's one-line messages.

usd-core prints TF_WARN diagnostics straight to the process's stderr, e.g.
`Warning: in _ReportErrors at line 3326 of .../stage.cpp -- In </MaterialX>: Could not open
asset @x.mtlx@ for reference introduced by @scene.usda@</Teapot>`, and its Python bindings offer
no diagnostic delegate to catch them. The loader and validate open stages inside
`usd_warnings_captured()`, which points file descriptor 2 at a temporary file for the duration,
then gives back each warning's message (the part after ` -- `, with the C++ function and file
left out), once each, in order. What is not a USD diagnostic goes back to stderr unchanged.
The callers drop what the project handles itself (the .mtlx arcs that mtlx/compose.py
composes) and report the rest in their own words. An error USD raises (Tf.ErrorException) is
quoted in one line by `usd_error_text`, the same way by the loader, validate and the CLI.
"""
from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile
import threading

# "Warning: in <function> at line <n> of <file> -- <message>" (also Error/Coding error/Status)
_DIAGNOSTIC = re.compile(
    r"^(?:Warning|Error|Coding Error|Coding error|Status|Runtime Error|Fatal Error):?"
    r"(?: in \S+ at line \d+ of \S+)? -- (?P<message>.*)$")
# one error of a Tf.ErrorException: "Error in '<function>' at line <n> in file <file> : '<message>'"
_RAISED = re.compile(r"Error in '[^']*' at line \d+ in file \S+ : '(?P<message>.*?)'\s*"
                     r"(?=Error in '|$)", re.S)
_LOCK = threading.RLock()  # one redirection of fd 2 at a time (nested ones: the innermost)


def parse_diagnostics(text: str) -> tuple[list[str], str]:
    """(messages of the USD diagnostics in `text`, once each and in order, the other text).
    A diagnostic's continuation lines (indented) belong to its message."""
    messages: list[str] = []
    other: list[str] = []
    current: list[str] | None = None
    for line in text.splitlines():
        match = _DIAGNOSTIC.match(line.strip())
        if match:
            if current is not None:
                messages.append(" ".join(current))
            current = [match.group("message").strip()]
        elif current is not None and line.startswith((" ", "\t")) and line.strip():
            current.append(line.strip())
        else:
            if current is not None:
                messages.append(" ".join(current))
                current = None
            if line.strip():
                other.append(line)
    if current is not None:
        messages.append(" ".join(current))
    return list(dict.fromkeys(messages)), "".join(f"{x}\n" for x in other)


def usd_error_text(exc: BaseException) -> str:
    """A USD error in one line: each message without its C++ function and file, root cause
    first (e.g. "/a/x.usda:3:3: Expected } at 'foo' in </A>; Failed to open layer @x.usda@")."""
    found = [" ".join(m.group("message").split()) for m in _RAISED.finditer(str(exc))]
    return "; ".join(dict.fromkeys(found)) or " ".join(str(exc).split()) or "unknown USD error"


@contextlib.contextmanager
def usd_warnings_captured():
    """Capture what USD's C++ code writes to stderr inside the block; yields a list that holds
    the diagnostics' messages (parse_diagnostics) after the block. Anything else written to
    fd 2 meanwhile is written back to stderr when the block ends."""
    messages: list[str] = []
    with _LOCK:
        try:
            sys.stderr.flush()
        except (AttributeError, ValueError):
            pass
        try:
            saved = os.dup(2)
        except OSError:  # no fd 2 (an embedded interpreter): nothing to capture
            yield messages
            return
        with tempfile.TemporaryFile(mode="w+b") as capture:
            os.dup2(capture.fileno(), 2)
            try:
                yield messages
            finally:
                os.dup2(saved, 2)
                os.close(saved)
                capture.seek(0)
                text = capture.read().decode("utf-8", "replace")
                found, other = parse_diagnostics(text)
                messages.extend(found)
                if other:
                    try:
                        sys.stderr.write(other)
                        sys.stderr.flush()
                    except (AttributeError, ValueError):
                        pass
