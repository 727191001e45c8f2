"""The loader's two failure channels: SceneError (cannot go on) and a warning log (went on)."""
from __future__ import annotations

import logging

LOG = logging.getLogger("usdsparkle.scene")


class SceneError(Exception):
    """The stage cannot be turned into a Scene: unreadable file, missing camera, bad value.

    `file`, `prim` and `attribute` name where the problem is (None when not applicable); the
    message already contains them, so the CLI can print `str(error)` as it is.
    """

    def __init__(self, message: str, *, file: str | None = None, prim: str | None = None,
                 attribute: str | None = None):
        self.file = file
        self.prim = prim
        self.attribute = attribute
        self.reason = message
        where = [part for part in (file, _prim_and_attr(prim, attribute)) if part]
        super().__init__(": ".join(where + [message]))

    @property
    def located(self) -> str:
        """`prim.attribute: reason`, without the file (for lists that name the file once)."""
        where = _prim_and_attr(self.prim, self.attribute)
        return f"{where}: {self.reason}" if where else self.reason

    def with_file(self, file: str) -> "SceneError":
        """The same error, naming `file` (for errors raised where the file is not known)."""
        return SceneError(self.reason, file=file, prim=self.prim, attribute=self.attribute)


def _prim_and_attr(prim: str | None, attribute: str | None) -> str | None:
    if prim and attribute:
        return f"{prim}.{attribute}"
    return prim or (attribute and f".{attribute}")


class WarningSink:
    """Collects warnings without repeats, in order, and sends each new one to the log once.
    `file`: the USD file a message is about, and `time` the time code of the frame it was
    first seen at, for the log record (`record.usd_file`, `record.usd_time`), so that a
    command prints `warning: FILE: /Prim.attr: ... (at time T)`; None where not applicable
    (a message that names its own file, or one from opening the stage)."""

    def __init__(self) -> None:
        self._seen: dict[str, None] = {}

    def warn(self, message: str, file: str | None = None, time: float | None = None) -> None:
        if message not in self._seen:
            self._seen[message] = None
            LOG.warning(message, extra={"usd_file": file, "usd_time": time})

    def extend(self, messages, file: str | None = None, time: float | None = None) -> None:
        for message in messages:
            self.warn(message, file, time)

    @property
    def messages(self) -> list[str]:
        return list(self._seen)
