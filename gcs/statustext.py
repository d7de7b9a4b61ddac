"""STATUSTEXT as people read it: chunked texts joined, severities by name.

MAVLink 2 splits a text longer than 50 characters into chunks that share a non-zero
``id`` and count up in ``chunk_seq``; a chunk shorter than 50 characters (NUL-padded)
ends the text. A text whose last chunk never arrives is emitted as it stands when the
same sender starts another one, or after ``MAX_CHUNKS`` chunks.
"""

from __future__ import annotations

from types import MappingProxyType
from typing import NamedTuple

from mavlink_dialect import mavlink

CHUNK_LEN = 50
MAX_CHUNKS = 20
SEVERITY_NAMES = MappingProxyType({
    v: e.name.removeprefix("MAV_SEVERITY_") for v, e in mavlink.enums["MAV_SEVERITY"].items()
    if not e.name.endswith("_ENUM_END")
})


def severity_name(severity: int) -> str:
    return SEVERITY_NAMES.get(severity, f"SEVERITY_{severity}")


class StatusText(NamedTuple):
    severity: int
    text: str
    sysid: int
    compid: int

    def __str__(self) -> str:
        return f"[{severity_name(self.severity)}] {self.text}"


class StatusTextAssembler:
    """Feed STATUSTEXT messages; get whole texts back."""

    def __init__(self):
        self._pending: dict[tuple[int, int], tuple[int, int, list[str]]] = {}  # src -> (id, severity, chunks)

    def feed(self, m) -> list[StatusText]:
        src = (m.get_srcSystem(), m.get_srcComponent())
        text = m.text if isinstance(m.text, str) else bytes(m.text).decode("utf-8", "replace")
        text = text.split("\0", 1)[0]
        msg_id = getattr(m, "id", 0) or 0
        out = []
        pending = self._pending.get(src)
        if pending is not None and pending[0] != msg_id:  # a new text began: the old one lost its end
            out.append(StatusText(pending[1], "".join(pending[2]), *src))
            del self._pending[src]
            pending = None
        if msg_id == 0:
            return out + [StatusText(m.severity, text, *src)]
        chunks = pending[2] if pending is not None else []
        chunks.append(text)
        if len(text) < CHUNK_LEN or len(chunks) >= MAX_CHUNKS:
            self._pending.pop(src, None)
            out.append(StatusText(m.severity, "".join(chunks), *src))
        else:
            self._pending[src] = (msg_id, m.severity, chunks)
        return out


def unshown(text: str, shown: list[str]) -> str:
    """A command's outcome less the vehicle texts just printed as they came: a line that is one of them
    (fault answers, "plant: " dropped) goes, and one that ends by quoting one (": TEXT") loses the quote."""
    out = []
    for ln in text.splitlines():
        if ln in shown or f"plant: {ln}" in shown:
            continue
        quoted = next((t for t in shown if t and ln.endswith(f": {t}")), None)
        out.append(ln[:-len(quoted) - 2] if quoted else ln)
    return "\n".join(out)
