"""The MAVLink 2 signing key file, read the same way by the vehicle and the ground station.

A key file holds the 32-byte secret either as 32 raw bytes or as 64 hex digits
(white space ignored). Both ends must accept exactly the same files, so this is
part of the shared contract rather than of either side.
"""

from __future__ import annotations

from pathlib import Path

from mavlink_dialect.transport import LinkError

KEY_LEN = 32


class SigningKeyError(LinkError):
    """Unreadable key or wrong length; one-line message for the user. A LinkError (a
    ValueError) so that code opening links reports it like a bad URL."""


def check_key(key: bytes) -> bytes:
    """The key as bytes; pymavlink does not check the length itself."""
    key = bytes(key)
    if len(key) != KEY_LEN:
        raise SigningKeyError(f"signing key must be {KEY_LEN} bytes, got {len(key)}")
    return key


def load_signing_key(path: str | Path) -> bytes:
    """Read a key file: 32 raw bytes, or 64 hex digits (whitespace ignored)."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise SigningKeyError(f"signing key {path}: {exc.strerror or exc}") from None
    if len(data) != KEY_LEN:
        text = b"".join(data.split())
        try:
            if len(text) == 2 * KEY_LEN:
                return bytes.fromhex(text.decode("ascii"))
        except (UnicodeDecodeError, ValueError):
            pass
        raise SigningKeyError(
            f"signing key {path}: expected {KEY_LEN} raw bytes or {2 * KEY_LEN} hex digits, got {len(data)} bytes"
        )
    return data
