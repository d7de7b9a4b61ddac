"""Reading a text file a user named (a command script, an ascent profile): a regular file, bounded, UTF-8.

Each failure is a :class:`TextFileError` with a short reason (without the path), which the caller turns
into its own one-line error. The read is bounded, so a device such as /dev/zero (size 0 to ``stat``) or a
huge file cannot eat memory.
"""

from __future__ import annotations

from pathlib import Path


class TextFileError(ValueError):
    """Why the file cannot be read as text (short, one line)."""


def read_user_text(path: Path, max_bytes: int) -> str:
    path = Path(path)
    if path.is_dir():
        raise TextFileError("is a directory")
    if path.exists() and not path.is_file():
        raise TextFileError("not a regular file")
    try:
        with open(path, "rb") as f:
            data = f.read(max_bytes + 1)
    except FileNotFoundError:
        raise TextFileError("no such file") from None
    except OSError as exc:
        raise TextFileError(exc.strerror or str(exc)) from None
    if len(data) > max_bytes:
        raise TextFileError(f"larger than {max_bytes} bytes")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise TextFileError(f"not UTF-8 text (byte {exc.start})") from None
