"""GroundLink: one vehicle-side MAVLink ground link.

``GroundLink(url, vehicle, ...)`` opens ``url`` with
:func:`mavlink_dialect.transport.open_link` (default in the CLI:
``udpout:127.0.0.1:14550``). The firmware calls ``service(time_us)`` every
scheduler tick with SIM time; it reads whatever the GCS sent, answers it, and
sends the streams that are due (rates in sim time, see ``streams``).

Identity: HEARTBEAT (MAV_TYPE_AIRSHIP, MAV_AUTOPILOT_GENERIC, custom_mode =
the phase in PX4's layout, mavlink_dialect/modes.py), AUTOPILOT_VERSION on request (MAVLINK2, PARAM_FLOAT,
PARAM_ENCODE_C_CAST, COMMAND_INT, MISSION_INT), TIMESYNC answers (tc1 = sim time
in ns), SYSTEM_TIME (UNIX time of the injected clock, boot time = sim time),
STATUSTEXT for vehicle events (phase changes, alarms) and rejected requests,
and a NAK to every MAVFTP request so clients fall back to the PARAM protocol.

Bounded work: one ``service`` call reads datagrams in batches of ``RX_BATCH`` and
handles them until ``RX_TIME_BUDGET_S`` of the injected clock or ``RX_MSG_BUDGET``
messages are used, checked before each message once ``RX_MIN_MSGS`` have been handled
(a tick always makes that much progress). When the budget runs out with messages still
pending, it is a flood if the tick handled ``RX_FLOOD_MSGS`` or more, or if the tick
before also ran out with messages pending (the backlog outlived a whole budget): then
the rest of the batch is dropped (``rx_dropped``) and pending datagrams are read and
discarded unparsed, up to ``RX_DISCARD_BUDGET`` (``rx_dropped_datagrams``), so the
queue stays short and a request arriving during a flood waits a tick or two. Otherwise
(a slow tick, a descheduled process) the rest of the batch is kept for the next tick.
A flood can lose requests but never stall the control loop that calls ``service``.

Sends are batched, and in lockstep held across calls: see ``firmware_sim.services.sending``.

Link URL options (loss, latency ...) run on sim time (``time_us`` of ``service``).

``link_up``: a ground station's HEARTBEAT (type MAV_TYPE_GCS, as PX4 counts them: a camera's, a companion
computer's or another vehicle's heartbeat does not keep the GCS failsafe quiet) or a command arrived within
the last ``LINK_SIM_S`` of sim time OR within the last ``LINK_WALL_S`` of the injected monotonic clock. The
second clause keeps the link up at a 1000x speed-up, where 5 sim seconds last 5
wall milliseconds; the first keeps a replayed/fast-forwarded session sane.

``clock`` (keyword, optional) provides ``monotonic_s()`` and ``unix_us()``; the
default reads the wall clock (``firmware_sim.clock.WallClock``). ``link`` (keyword,
optional) injects an already open transport instead of a URL (tests, inproc).
"""

from __future__ import annotations

import collections
import logging
import select
import struct
from pathlib import Path

from mavlink_dialect import mavlink
from mavlink_dialect.transport import LinkError, UdpLink, open_link

from firmware_sim.clock import WallClock
from firmware_sim.services.commands import CommandService
from firmware_sim.services.missions import MissionService
from firmware_sim.services.params import ParamService
from firmware_sim.services.sending import BatchedSends
from firmware_sim.services.signing import STAT_KEYS, SigningGuard
from mavlink_dialect.signing_key import check_key
from firmware_sim.services.streams import Streams

M = mavlink
log = logging.getLogger(__name__)

RX_BATCH = 64
RX_MSG_BUDGET = 2048
RX_TIME_BUDGET_S = 0.004
RX_DISCARD_BUDGET = 4096
RX_FLOOD_MSGS = 256  # more than any ground station sends in one tick (a parameter fetch is ~35)
RX_MIN_MSGS = 64  # handled in every tick before the clock is consulted (also spares the clock reads)
LINK_SIM_S = 5.0
LINK_WALL_S = 3.0
#: MISSION_ITEM_REACHED is checked after every vehicle event (a segment reached is one) and on this
#: sim-time grid, which the default 2 Hz streams share: the telemetry snapshot built for them serves the
#: check too, and frames between them build none.
REACHED_POLL_US = 500_000
CAPABILITIES = (
    M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
    | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
)
SW_VERSION = (0, 1, 0)
_FTP_OP_NAK = 129
_FTP_OPEN_FILE_RO = 4
_FTP_ERR_FAIL = 1
_FTP_ERR_FILE_NOT_FOUND = 10
_STATUSTEXT_LEN = 50
_MAV_TYPE_GCS = M.MAV_TYPE_GCS
_STAT_KEYS = (
    "rx_msgs", "rx_dropped", "rx_dropped_datagrams", "rx_truncated", "tx_msgs", "tx_errors", "rx_bad_frames", "gcs_heartbeats", "commands", "acks", "commands_duplicate",
    "commands_rejected", "param_lists", "param_sets", "param_sets_rejected", "mission_uploads_started",
    "mission_uploads_accepted", "mission_uploads_rejected", "mission_uploads_cancelled", "mission_rerequests",
    "mission_items_duplicate", "mission_items_out_of_order", "ftp_naks", "statustexts",
) + STAT_KEYS


def _never(timeout_ms: float) -> bool:
    return False


class _SimTime:
    """The impairment clock of a ground link: sim seconds of its last service call."""

    def __init__(self, gl):
        self.gl = gl

    def monotonic_s(self) -> float:
        return self.gl.time_us * 1e-6


class GroundLink(BatchedSends):
    def __init__(self, url, vehicle, *, sysid: int = 1, compid: int = 1, signing_key: bytes | None = None,
                 allow_unsigned_heartbeat: bool = False, param_file: Path | None = None,
                 load_param_file: bool = True, clock=None, link=None, hub=None):
        self.vehicle = vehicle
        self.sysid, self.compid = sysid, compid
        self.clock = clock if clock is not None else WallClock()
        self.stats: collections.Counter = collections.Counter({k: 0 for k in _STAT_KEYS})
        if signing_key is not None:
            signing_key = check_key(signing_key)  # fail before opening a socket
        self.time_us = 0
        self.link = link if link is not None else open_link(url, source_system=sysid, source_component=compid, hub=hub,
                                                            clock=_SimTime(self))
        self.mav = self.link.mav
        self._rx_ready = None  # poll(0) of a UDP link's socket: a tick with nothing pending skips recv()
        self._rx_carry: list = []  # messages read but not handled when a slow tick ran out of budget
        self._rx_overrun = False  # the last tick ran out of budget with messages pending
        if isinstance(self.link, UdpLink):
            poller = select.poll()
            poller.register(self.link.fileno(), select.POLLIN)
            self._rx_ready = poller.poll
        self.signing = None
        if signing_key is not None:
            self.signing = SigningGuard(self.mav, signing_key, stats=self.stats, unix_us=self.clock.unix_us(),
                                        allow_unsigned_heartbeat=allow_unsigned_heartbeat)
        self._gcs_seen_sim_us: int | None = None
        self._gcs_seen_wall_s: float | None = None
        self._next_reached_poll_us = 0
        self._vehicle_event = False  # the vehicle reported something since the last service()
        self._statustext_id = 0
        self._tel = None
        self._closed = False
        #: Sim µs of the newest TIMESYNC request of ours a ground station has answered (None before one): it
        #: has read everything sent before that request (see request_timesync).
        self.gcs_answered_us: int | None = None
        self._timesync_sent_us = -1
        # Lockstep pacing state, kept by the SITL loop (firmware_sim.app, GCS_PACE_S).
        self.pace_next_request_us = 0
        self.pace_given_up = False
        self._init_sends(self.clock.monotonic_s())
        self.streams = Streams(self)
        self.params = ParamService(self, param_file, load_param_file)
        self.commands = CommandService(self)
        self.missions = MissionService(self)
        self._dispatch = {
            "HEARTBEAT": self._on_heartbeat,
            "PING": self._on_ping,
            "PARAM_REQUEST_LIST": self.params.handle,
            "PARAM_REQUEST_READ": self.params.handle,
            "PARAM_SET": self.params.handle,
            "COMMAND_LONG": self.commands.handle,
            "COMMAND_INT": self.commands.handle,
            "TIMESYNC": self._on_timesync,
            "FILE_TRANSFER_PROTOCOL": self._on_ftp,
            "SETUP_SIGNING": self._on_setup_signing,
            "SET_MODE": self.commands.handle_set_mode,
        }
        for t in ("MISSION_COUNT", "MISSION_ITEM", "MISSION_ITEM_INT", "MISSION_REQUEST_LIST", "MISSION_REQUEST",
                  "MISSION_REQUEST_INT", "MISSION_CLEAR_ALL", "MISSION_ACK", "MISSION_SET_CURRENT"):
            self._dispatch[t] = self.missions.handle
        vehicle.add_event_listener(self._on_vehicle_event)

    # --- public -----------------------------------------------------------------------
    @property
    def link_up(self) -> bool:
        if self._gcs_seen_sim_us is not None and self.time_us - self._gcs_seen_sim_us <= LINK_SIM_S * 1e6:
            return True
        return self._gcs_seen_wall_s is not None and self.clock.monotonic_s() - self._gcs_seen_wall_s <= LINK_WALL_S

    def gcs_last_seen(self) -> tuple[int | None, float | None]:
        """(sim µs, monotonic s) of the last GCS heartbeat, None before the first (failsafe input)."""
        return self._gcs_seen_sim_us, self._gcs_seen_wall_s

    @property
    def time_boot_ms(self) -> int:
        return (self.time_us // 1000) & 0xFFFFFFFF

    def service(self, time_us: int) -> None:
        # What this tick sends leaves in one write, or is held (firmware_sim.services.sending).
        self._batch = [] if getattr(self.link, "impairment", None) is None else None
        self._urgent = False
        self.now_s = self.clock.monotonic_s()  # this call's wall time, for the streams and the holding
        try:
            self._service(time_us)
        finally:
            batch, self._batch = self._batch, None
            if batch or (batch is not None and self._held):
                self._flush(batch)

    def _service(self, time_us: int) -> None:
        self.time_us = int(time_us)
        self._tel = None
        if self.signing is not None:
            self.signing.tick(self.clock.unix_us())
        ready = self._rx_ready
        if ready is None or ready(0) or self._rx_carry or self.link.impairment is not None:  # impaired: on time
            self._receive()
            self.stats["rx_bad_frames"] = getattr(self.link, "bad_frames", 0)
            self.stats["rx_truncated"] = getattr(self.link, "truncated", 0)
        params = self.params
        if params.pending or params.dirty:
            params.service()
        self.streams.service(self.time_us)
        tel = None
        if self.time_us >= self._next_reached_poll_us or self._vehicle_event:
            self._next_reached_poll_us = (self.time_us // REACHED_POLL_US + 1) * REACHED_POLL_US
            self._vehicle_event = False
            tel = self.telemetry()
        if tel is not None or self.missions.uploading:
            self.missions.service(tel)
        self._tel = None

    def _receive(self) -> None:
        """Handle what arrived, within the tick's budget (see module docstring)."""
        if self._closed:  # the transport was lost (an impaired link still gets here every tick)
            return
        stats, dispatch = self.stats, self._dispatch
        msgs, self._rx_carry = self._rx_carry, []
        t_end = None
        handled = 0
        while True:
            if not msgs:
                try:
                    msgs = self.link.recv(max_packets=RX_BATCH)
                except LinkError as exc:  # a serial ground link hung up: the firmware flies on without it
                    self._link_lost(exc)
                    return
                if not msgs:
                    self._rx_overrun = False  # the queue is empty
                    return
            if t_end is None:  # the clock is read only when something arrived (every frame in lockstep)
                t_end = self.clock.monotonic_s() + RX_TIME_BUDGET_S
            for i, msg in enumerate(msgs):
                if handled >= RX_MIN_MSGS and (handled >= RX_MSG_BUDGET or self.clock.monotonic_s() >= t_end):
                    self._out_of_budget(msgs[i:], handled)
                    return
                handled += 1
                stats["rx_msgs"] += 1
                handler = dispatch.get(msg.get_type())
                if handler is not None:
                    try:
                        handler(msg)
                    except Exception:  # one malformed request must not take the link down
                        log.exception("handling %s", msg.get_type())
                    self._tel = None  # the handler may have changed the vehicle
            msgs = None

    def _out_of_budget(self, rest: list, handled: int) -> None:
        """A flood has its backlog discarded, so that the queue stays fresh; a slow tick keeps ``rest``."""
        ready = self._rx_ready
        if not rest and (ready is None or not ready(0)):
            self._rx_overrun = False  # the budget ran out exactly as the queue emptied
            return
        flood = handled >= RX_FLOOD_MSGS or self._rx_overrun
        self._rx_overrun = True
        if not flood:
            self._rx_carry = rest
            return
        self.stats["rx_dropped"] += len(rest)
        discard = getattr(self.link, "discard", None)
        if discard is not None:
            self.stats["rx_dropped_datagrams"] += discard(RX_DISCARD_BUDGET)

    def telemetry(self):
        """vehicle.telemetry(), built at most once per service call."""
        if self._tel is None:
            self._tel = self.vehicle.telemetry()
        return self._tel

    def close(self) -> None:
        self.params.close()  # a change still waiting for its save (SAVE_INTERVAL_S) is kept, link or not
        if self._held and not self._closed:
            held, self._held = self._held, []
            self._write(held)
        self._closed = True  # the vehicle keeps our listeners; later events must not hit a closed socket
        self.link.close()

    # --- helpers for the services -----------------------------------------------------
    def _link_lost(self, exc: LinkError) -> None:
        """The transport is gone for good: say so once, then neither read nor write it again."""
        log.error("ground link %s", exc)
        self._closed = True
        self._rx_ready = _never
        self._rx_carry = []
        self._held = []

    def addressed_to_me(self, msg) -> bool:
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        return ts in (0, self.sysid) and tc in (0, self.compid)

    def statustext(self, severity: int, text: str) -> None:
        """STATUSTEXT; texts longer than 50 bytes go out in chunks (MAVLink 2 id/chunk_seq)."""
        data = text.encode("utf-8", errors="replace")
        self.stats["statustexts"] += 1
        log.info("STATUSTEXT %d: %s", severity, text)
        if len(data) <= _STATUSTEXT_LEN:
            self.send(self.mav.statustext_encode(severity, data))
            return
        self._statustext_id = self._statustext_id % 0xFFFF + 1
        chunks = [data[i:i + _STATUSTEXT_LEN] for i in range(0, len(data), _STATUSTEXT_LEN)]
        for n, chunk in enumerate(chunks):
            self.send(self.mav.statustext_encode(severity, chunk, self._statustext_id, n))

    def autopilot_version(self):
        major, minor, patch = SW_VERSION
        sw = (major << 24) | (minor << 16) | (patch << 8) | 255  # FIRMWARE_VERSION_TYPE_OFFICIAL
        custom = [0] * 8  # flight_custom_version: the first 8 bytes of a git hash by convention; none here
        uid = (0xA1 << 56) | (self.sysid << 8) | self.compid
        return self.mav.autopilot_version_encode(CAPABILITIES, sw, 0, 0, 0, custom, [0] * 8, [0] * 8, 0, 0, uid)

    # --- handlers ---------------------------------------------------------------------
    def _on_vehicle_event(self, severity: int, text: str) -> None:
        self._vehicle_event = True
        self.statustext(severity, text)

    def note_peer(self) -> None:
        """A ground station spoke (HEARTBEAT or a command): the link is up."""
        self._gcs_seen_sim_us = self.time_us
        self._gcs_seen_wall_s = self.clock.monotonic_s()

    def _on_heartbeat(self, msg) -> None:
        if msg.type != _MAV_TYPE_GCS:
            return  # another component (camera, companion computer, vehicle) or our own echo on a shared bus
        self.stats["gcs_heartbeats"] += 1
        self.note_peer()

    def _on_ping(self, msg) -> None:
        # A request has target 0/0; the answer echoes its seq and time, addressed to the sender.
        if msg.target_system == 0 and msg.target_component == 0:
            self.send(self.mav.ping_encode(msg.time_usec, msg.seq, msg.get_srcSystem(), msg.get_srcComponent()))

    def request_timesync(self) -> None:
        """A TIMESYNC request stamped with the sim time (ts1, ns). Answered (tc1 != 0, ts1 echoed), it tells
        that the ground station has read every message sent before it: the link is in order."""
        self._timesync_sent_us = self.time_us
        self.send(self.mav.timesync_encode(0, self.time_us * 1000))

    def on_plant_reset(self) -> None:
        """Sim time restarted (plant reset, a new flight from t = 0): what is timed in sim time starts again, or
        the streams would stay silent and a GCS loss go unnoticed until the new time passed the old."""
        self.forget_timesync()
        self.streams.restart()
        self._next_reached_poll_us = 0
        if self._gcs_seen_sim_us is not None:
            self._gcs_seen_sim_us = 0  # the station was there: its silence counts from the new start

    def forget_timesync(self) -> None:
        """Sim time restarted (plant reset): earlier requests and answers no longer count."""
        self.gcs_answered_us = None
        self._timesync_sent_us = -1
        self.pace_next_request_us = 0

    def _on_timesync(self, msg) -> None:
        if msg.tc1 == 0:  # a request
            self.send(self.mav.timesync_encode(self.time_us * 1000, msg.ts1))
            return
        if msg.get_srcSystem() == self.sysid:
            return  # our own answer echoed on a shared bus
        # An answer: only a stamp of ours counts (whole µs, not newer than the newest request sent).
        ts1 = msg.ts1
        if ts1 >= 0 and ts1 % 1000 == 0 and ts1 // 1000 <= self._timesync_sent_us:
            answered = ts1 // 1000
            if self.gcs_answered_us is None or answered > self.gcs_answered_us:
                self.gcs_answered_us = answered

    def _on_ftp(self, msg) -> None:
        if msg.target_system not in (0, self.sysid) or msg.target_component not in (0, self.compid):
            return
        payload = bytes(msg.payload)
        if len(payload) < 12:
            return
        seq, session, opcode = struct.unpack_from("<HBB", payload)
        err = _FTP_ERR_FILE_NOT_FOUND if opcode == _FTP_OPEN_FILE_RO else _FTP_ERR_FAIL
        reply = struct.pack("<HBBBBBBI", (seq + 1) & 0xFFFF, session, _FTP_OP_NAK, 1, opcode, 0, 0, 0) + bytes([err])
        reply += bytes(251 - len(reply))
        self.stats["ftp_naks"] += 1
        self.send(self.mav.file_transfer_protocol_encode(0, msg.get_srcSystem(), msg.get_srcComponent(), reply))

    def _on_setup_signing(self, msg) -> None:
        # The key is configuration (--signing-key), never set over the air: an unsigned link would let
        # anyone install a key and lock the real GCS out. A GCS confirming the same key is fine.
        if not self.addressed_to_me(msg):
            return
        if self.signing is not None and bytes(msg.secret_key) == self.signing.key:
            return
        self.statustext(M.MAV_SEVERITY_WARNING, "SETUP_SIGNING ignored: the key comes from --signing-key")
