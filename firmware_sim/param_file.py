"""The ``.parm`` parameter file: strict reading and the precedence it takes part in.

Precedence, lowest first: the table's defaults, the vehicle constants of the
scenario the in-process plant flies (THR_*, VALVE_*, M_HE_KG, M_S_KG,
HULL_VOL_M3), the parameter file, ``--set NAME=VALUE``. A file may not move a
vehicle constant away from the scenario it is flown with: a stale file would fly a
different airship than the plant simulates. Such values are kept at the
scenario's and reported in one warning line; ``--set`` still overrides them.

Format: ``NAME VALUE`` (or ``NAME,VALUE``) per line, ``#`` comments, every line
ending in a newline as written by ``ParamTable.save``. A bad file is refused as a
whole with one line (:class:`ParamFileError`): not a regular text file, binary,
a last line without its newline (the file was cut while being written), a line
that is not NAME VALUE, a value that is not a finite number in range, or values
that break a pair such as THR_MIN_N <= THR_MAX_N.
Unknown names are only warned about (files written by a newer firmware).
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

log = logging.getLogger(__name__)

_MAX_BYTES = 1 << 20


class ParamFileError(ValueError):
    """A parameter file that cannot be used; one line for the user."""


def read_param_file(path: Path | str) -> list[tuple[int, str, float]]:
    """``[(line number, NAME, value)]``; raises :class:`ParamFileError`."""
    path = Path(path)
    if not path.is_file():
        raise ParamFileError(f"{path}: not a regular file")
    try:
        data = path.read_bytes()[: _MAX_BYTES + 1]
    except OSError as exc:
        raise ParamFileError(f"{path}: {exc.strerror or exc}") from None
    if len(data) > _MAX_BYTES:
        raise ParamFileError(f"{path}: larger than {_MAX_BYTES} bytes, not a parameter file")
    if b"\0" in data:
        raise ParamFileError(f"{path}: binary data, not a parameter file")
    try:
        text = data.decode("utf-8-sig")  # a BOM (Windows editors) must not glue itself to the first name
    except UnicodeDecodeError:
        raise ParamFileError(f"{path}: not UTF-8 text, not a parameter file") from None
    lines = text.splitlines(keepends=True)
    out = []
    for n, raw in enumerate(lines, 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if not raw.endswith(("\n", "\r")):
            raise ParamFileError(f"{path}:{n}: last line {line!r} has no newline: the file is truncated")
        parts = line.replace(",", " ").split()
        if len(parts) != 2:
            raise ParamFileError(f"{path}:{n}: expected 'NAME VALUE', got {line!r}")
        name, value = parts
        try:
            v = float(value)
        except ValueError:
            raise ParamFileError(f"{path}:{n}: {name}: {value!r} is not a number") from None
        if not math.isfinite(v):
            raise ParamFileError(f"{path}:{n}: {name}: {value!r} is not finite")
        out.append((n, name, v))
    return out


def apply_param_file(table, path: Path | str, protected: dict[str, float] | None = None) -> list[str]:
    """Apply ``path`` to ``table`` (all or nothing); returns one-line warnings (also logged).

    ``protected``: values the file must not change (the scenario's vehicle constants).
    """
    entries = read_param_file(path)
    protected = protected or {}
    known = set(table.names())
    apply, unknown, kept = [], [], []
    for n, name, v in entries:
        if name not in known:
            unknown.append(name)
            continue
        ok, reason = table.check(name, v)
        if not ok:
            raise ParamFileError(f"{path}:{n}: {reason}")
        if name in protected and not math.isclose(v, protected[name], rel_tol=1e-9, abs_tol=1e-12):
            kept.append(f"{name} {v:g} (scenario {protected[name]:g})")
            continue
        apply.append((name, v))
    ok, reason = table.set_many(apply)  # all or nothing; pairs such as THR_MIN_N <= THR_MAX_N on the file's result
    if not ok:
        line = max((n for n, name, _ in entries if reason.startswith(f"{name}:")), default=0)
        raise ParamFileError(f"{path}:{line}: {reason}" if line else f"{path}: {reason}")
    warnings = []
    if kept:
        warnings.append(f"{path}: vehicle constants differ from the scenario, scenario kept: {', '.join(kept)}; "
                        "use --set to override")
    if unknown:
        warnings.append(f"{path}: unknown parameters ignored: {', '.join(unknown)}")
    for w in warnings:
        log.warning("%s", w)
    return warnings
