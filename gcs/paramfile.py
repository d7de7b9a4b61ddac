"""Parameter files for ``param load``: ``NAME VALUE`` per line (``#`` comments, commas allowed), as
``param save`` writes them and MAVProxy reads them.

The file is read bounded and must be UTF-8; every line is checked before anything is sent, and a bad
line is skipped and named (MAVProxy does the same) instead of stopping the load half way.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable, NamedTuple

from gcs.client import ClientError
from gcs.cmdargs import number
from gcs.textfile import TextFileError, read_user_text

#: A parameter file holds a few hundred lines; anything this large is the wrong file.
PARAM_FILE_MAX_BYTES = 1 << 20
#: PARAM_SET.param_id is char[16].
NAME_MAX = 16


class ParamLine(NamedTuple):
    lineno: int
    name: str
    value: float


class ParamFile(NamedTuple):
    entries: tuple[ParamLine, ...]
    #: "line N NAME: why" for each line that will not be sent
    skipped: tuple[str, ...]

    @property
    def total(self) -> int:
        return len(self.entries) + len(self.skipped)


def read_text(path: str | Path) -> str:
    try:
        return read_user_text(Path(path), PARAM_FILE_MAX_BYTES)
    except TextFileError as exc:
        raise ClientError(f"param load {path}: {exc}, not a parameter file") from None


def parse(text: str, known: Iterable[str] | None = None) -> ParamFile:
    """Check every line; ``known`` (the vehicle's fetched names) also refuses names it lacks."""
    names = {n.upper() for n in known} if known is not None else None
    entries: list[ParamLine] = []
    skipped: list[str] = []
    for n, raw in enumerate(text.splitlines(), 1):
        parts = raw.split("#", 1)[0].replace(",", " ").split()
        if not parts:
            continue
        name = parts[0].upper()
        if len(parts) < 2:
            skipped.append(f"line {n} {parts[0]}: no value")
        elif len(name) > NAME_MAX:
            skipped.append(f"line {n} {parts[0][:NAME_MAX]}...: name longer than {NAME_MAX} characters")
        elif names is not None and name not in names:
            skipped.append(f"line {n} {name}: unknown parameter")
        else:
            try:
                entries.append(ParamLine(n, name, number(parts[1], name)))
            except ClientError as exc:
                skipped.append(f"line {n} {exc}")
    return ParamFile(tuple(entries), tuple(skipped))


def load(client, path: str | Path) -> tuple[bool, str]:
    """``param load``: check the file, set each good line, name the skipped ones -> (all set, summary)."""
    c = client
    # Names are checked against the vehicle's list only when it was fetched whole (param list).
    fetched = c.param_count > 0 and len(c.params) >= c.param_count
    pf = parse(read_text(path), c.params if fetched else None)
    skipped = list(pf.skipped)
    done = 0
    for e in pf.entries:
        try:
            ok, _ = c.param_set(e.name, e.value)
        except ClientError as exc:  # e.g. a name this vehicle lacks: no PARAM_VALUE answers it
            skipped.append(f"line {e.lineno} {exc}")
            continue
        if ok:
            done += 1
        else:
            skipped.append(f"line {e.lineno} {e.name}: rejected, unchanged")
    skipped.sort(key=lambda t: int(t.split()[1]))
    return not skipped, f"set {done} of {pf.total}" + (f" (skipped: {'; '.join(skipped)})" if skipped else "")
