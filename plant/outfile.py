"""Output files of the plant's commands (port files, reports): checked before the work starts, written whole.

A file is written to a temporary file beside it and renamed over it, so a reader (a test waiting
for a port file) never sees half of it; a target that exists but is not a regular file (a device
such as /dev/null, a FIFO) is refused, since the rename would replace it.
"""

from __future__ import annotations

import os
from pathlib import Path


def unwritable(path: Path) -> str | None:
    """Why ``path`` cannot be written (checked before any check runs, so a verdict is never lost to a typo)."""
    parent = path.parent
    if path.is_dir():
        return "is a directory"
    if path.exists() and not path.is_file():  # the rename below would replace a device such as /dev/null
        return "is not a regular file"
    if not parent.is_dir():
        return f"folder {parent} does not exist"
    probe = _tmp_beside(path)
    try:  # the way it is written later: a temporary file beside it, renamed
        probe.touch(exist_ok=False)
        probe.unlink()
    except OSError as exc:
        return f"cannot write there ({exc.strerror or exc})"
    return None


def _tmp_beside(path: Path) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


def write_atomic(path: Path, text: str) -> None:
    """Write to a temporary file beside ``path`` and rename it: a reader never sees half of it."""
    tmp = _tmp_beside(path)
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
