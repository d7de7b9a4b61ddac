"""The MAVLink 2 signing key file, read the same way by the vehicle and the ground station.

A key file holds the 32-byte secret either as 32 raw bytes or as 64 hex digits
(white space ignored). Both ends must accept exactly the same files, so this is
part of the shared contract rather than of either side.

An all-zero key is refused (it is what an unset key reads as, and anyone can sign
with it). A key file that users other than its owner may read is used, with one
warning line (``chmod 600 FILE``), as ssh does for keys it still accepts.
"""

from __future__ import annotations

import logging
import os
import stat
from pathlib import Path

from mavlink_dialect.transport import LinkError

KEY_LEN = 32
log = logging.getLogger(__name__)


class SigningKeyError(LinkError):
    """Unreadable key or wrong length; one-line message for the user. A LinkError (a
    ValueError) so that code opening links reports it like a bad URL."""


def check_key(key: bytes) -> bytes:
    """The key as bytes; pymavlink does not check the length itself."""
    key = bytes(key)
    if len(key) != KEY_LEN:
        raise SigningKeyError(f"signing key must be {KEY_LEN} bytes, got {len(key)}")
    if not any(key):
        raise SigningKeyError("signing key is all zeros: generate a random one (e.g. head -c 32 /dev/urandom)")
    return key


def readable_by_others(path: str | Path) -> bool:
    """True when group or other users may read ``path`` (POSIX mode bits)."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return False
    return bool(mode & (stat.S_IRGRP | stat.S_IROTH))


def load_signing_key(path: str | Path) -> bytes:
    """Read a key file: 32 raw bytes, or 64 hex digits (whitespace ignored)."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise SigningKeyError(f"signing key {path}: {exc.strerror or exc}") from None
    key = None
    if len(data) == KEY_LEN:
        key = data
    else:
        text = b"".join(data.split())
        try:
            if len(text) == 2 * KEY_LEN:
                key = bytes.fromhex(text.decode("ascii"))
        except (UnicodeDecodeError, ValueError):
            pass
    if key is None:
        raise SigningKeyError(
            f"signing key {path}: expected {KEY_LEN} raw bytes or {2 * KEY_LEN} hex digits, got {len(data)} bytes"
        )
    try:
        check_key(key)
    except SigningKeyError as exc:
        raise SigningKeyError(f"signing key {path}: {exc}") from None
    if readable_by_others(path):
        log.warning("signing key %s is readable by other users: chmod 600 %s", path, path)
    return key
