"""Reading a TOML file a user gave: a regular file, at most a given size, UTF-8, not nested too deeply.

Each failure is a :class:`TomlFileError` with a one-line reason (without the path), which the
caller turns into its own one-line error (a scenario's, a campaign's).
"""

from __future__ import annotations

import tomllib
from pathlib import Path


class TomlFileError(ValueError):
    """Why the file could not be read as TOML (one line)."""


def read_toml(path: Path, max_bytes: int) -> dict:
    """The parsed TOML of ``path``; ``max_bytes`` stops a device such as /dev/zero or a huge file eating memory."""
    if path.exists() and not path.is_file():  # a folder, a device, a FIFO: reading it would fail or never end
        raise TomlFileError("is not a regular file")
    try:
        with path.open("rb") as f:
            data = f.read(max_bytes + 1)
    except FileNotFoundError:
        raise TomlFileError("file not found") from None
    except OSError as exc:
        raise TomlFileError(f"cannot read ({exc.strerror or exc})") from None
    if len(data) > max_bytes:
        raise TomlFileError(f"larger than {max_bytes} bytes")
    try:
        return tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise TomlFileError(f"cannot read ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise TomlFileError(f"TOML syntax error ({exc})") from None
    except RecursionError:  # tomllib recurses once per nesting level
        raise TomlFileError("nested too deeply") from None
