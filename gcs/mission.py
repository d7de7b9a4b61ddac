"""Mission micro-service, client side: upload, download, clear (issue #5 §3, issue #4 §5).

Upload: MISSION_COUNT -> (MISSION_REQUEST_INT seq -> MISSION_ITEM_INT seq)* -> MISSION_ACK.
The vehicle drives the transfer; we resend the last message when it goes quiet,
answer duplicate requests again, and stop on the final MISSION_ACK.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from gcs.client import MISSION_RESULT_NAMES, ClientError, VehicleClient
from mavlink_dialect import mavlink

log = logging.getLogger(__name__)

_MISSION_TYPE = mavlink.MAV_MISSION_TYPE_MISSION


@dataclass(frozen=True)
class MissionItem:
    """The fields of MISSION_ITEM_INT that an ascent mission uses."""

    command: int
    frame: int = mavlink.MAV_FRAME_MISSION
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    autocontinue: int = 1

    def to_msg(self, target_system: int, target_component: int, seq: int):
        return mavlink.MAVLink_mission_item_int_message(
            target_system, target_component, seq, self.frame, self.command, 0, self.autocontinue,
            self.param1, self.param2, self.param3, self.param4, self.x, self.y, self.z, _MISSION_TYPE,
        )

    @classmethod
    def from_msg(cls, m) -> "MissionItem":
        return cls(m.command, m.frame, m.param1, m.param2, m.param3, m.param4, m.x, m.y, m.z, m.autocontinue)


def _is(m, *types) -> bool:
    return m.get_type() in types and getattr(m, "mission_type", 0) == _MISSION_TYPE


def upload(client: VehicleClient, items: list[MissionItem], *, timeout_s: float = 1.5, retries: int = 10) -> None:
    """Upload ``items``; raises ClientError with the vehicle's MISSION_ACK result if refused."""
    ts, tc = client.target_system, client.target_component
    count_msg = mavlink.MAVLink_mission_count_message(ts, tc, len(items), _MISSION_TYPE)
    client.send(count_msg)
    last_sent = count_msg
    misses = 0
    while True:
        m = client.wait_message(
            lambda m: _is(m, "MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"), timeout_s
        )
        if m is None:
            misses += 1
            if misses > retries:
                raise ClientError("mission upload: vehicle stopped answering")
            client.send(last_sent)  # our message or its request was lost
            continue
        misses = 0
        if m.get_type() == "MISSION_ACK":
            if m.type == mavlink.MAV_MISSION_ACCEPTED:
                return
            raise ClientError(f"mission upload refused: {MISSION_RESULT_NAMES.get(m.type, m.type)}")
        if not 0 <= m.seq < len(items):
            raise ClientError(f"mission upload: vehicle asked for item {m.seq} of {len(items)}")
        last_sent = items[m.seq].to_msg(ts, tc, m.seq)
        client.send(last_sent)


def download(client: VehicleClient, *, timeout_s: float = 1.5, retries: int = 10) -> list[MissionItem]:
    ts, tc = client.target_system, client.target_component
    count = None
    for _ in range(retries + 1):
        client.send(mavlink.MAVLink_mission_request_list_message(ts, tc, _MISSION_TYPE))
        m = client.wait_message(lambda m: _is(m, "MISSION_COUNT"), timeout_s)
        if m is not None:
            count = m.count
            break
    if count is None:
        raise ClientError("mission download: no MISSION_COUNT")
    items: list[MissionItem] = []
    while len(items) < count:
        seq = len(items)
        for _ in range(retries + 1):
            client.send(mavlink.MAVLink_mission_request_int_message(ts, tc, seq, _MISSION_TYPE))
            m = client.wait_message(lambda m: _is(m, "MISSION_ITEM_INT") and m.seq == seq, timeout_s)
            if m is not None:
                items.append(MissionItem.from_msg(m))
                break
        else:
            raise ClientError(f"mission download: item {seq} never arrived")
    client.send(mavlink.MAVLink_mission_ack_message(ts, tc, mavlink.MAV_MISSION_ACCEPTED, _MISSION_TYPE))
    return items


def clear(client: VehicleClient, *, timeout_s: float = 1.5, retries: int = 3) -> None:
    ts, tc = client.target_system, client.target_component
    for _ in range(retries + 1):
        client.send(mavlink.MAVLink_mission_clear_all_message(ts, tc, _MISSION_TYPE))
        m = client.wait_message(lambda m: _is(m, "MISSION_ACK"), timeout_s)
        if m is not None:
            if m.type == mavlink.MAV_MISSION_ACCEPTED:
                return
            raise ClientError(f"mission clear refused: {MISSION_RESULT_NAMES.get(m.type, m.type)}")
    raise ClientError("mission clear: no MISSION_ACK")
