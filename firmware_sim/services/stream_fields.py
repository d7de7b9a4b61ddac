"""From telemetry values to stream message fields: None-aware floats, and per message id the maker that
turns a message's fields into what the link sends (a packed payload on a byte link, else a checked
pymavlink message)."""

from __future__ import annotations

from typing import Callable

from mavlink_dialect import mavlink
from mavlink_dialect.fastcodec import factory, packer


def field_float(x) -> float:
    """A float field from a telemetry value; None (not known) is NaN."""
    return float("nan") if x is None else float(x)


def field_floats(values: tuple) -> tuple:
    """``field_float`` of each value: ``float`` in C, and the None-aware path only when a value is None."""
    try:
        return tuple(map(float, values))
    except TypeError:
        return tuple(map(field_float, values))


def _validated(pack: Callable, make: Callable) -> Callable:
    def build(*fields):
        pack(*fields)  # a field out of its type's range fails here, where the stream drops the message, not in the link
        return make(*fields)
    return build


def makers(fast: bool, msg_ids) -> dict[int, Callable]:
    """Per message id of ``msg_ids``, what turns the message's fields (constructor order) into what the link
    sends: on a byte link (``fast``) the packed payload (``fastcodec.packer``), else the pymavlink message,
    checked by packing it once."""
    out = {}
    for msg_id in msg_ids:
        cls = mavlink.mavlink_map[msg_id]
        pack, make = packer(cls), factory(cls)
        out[msg_id] = pack if fast and pack is not None else (make if pack is None else _validated(pack, make))
    return out
