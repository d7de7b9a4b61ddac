"""Vehicle client over a ``mavlink_dialect.transport`` link.

One object owns the link: it pumps incoming messages (sequence-gap counting,
latest-telemetry state, listeners such as the tlog and Rerun loggers), sends the
GCS heartbeat at 1 Hz, and implements the request/response micro-services
(commands with retries, parameters, missions, message intervals, signing).
Every wait keeps pumping, so no telemetry is dropped while a request is pending.
"""

from __future__ import annotations

from types import MappingProxyType

import logging
import math
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from gcs.linkstats import SequenceTracker, TimeGapTracker
from gcs.statustext import StatusTextAssembler
from gcs.telemetry import TelemetryState, is_vehicle_heartbeat
from mavlink_dialect import mavlink, signing_key

log = logging.getLogger(__name__)

RESULT_NAMES = MappingProxyType({k: v.name.replace("MAV_RESULT_", "") for k, v in mavlink.enums["MAV_RESULT"].items()})
MISSION_RESULT_NAMES = MappingProxyType({k: v.name for k, v in mavlink.enums["MAV_MISSION_RESULT"].items()})
#: Wall seconds without a frame from the vehicle after which the link is down (MAVProxy's "link 1 down").
LINK_TIMEOUT_S = 5.0
#: Seconds between 1970-01-01 and 2015-01-01, the MAVLink signing epoch.
_SIGNING_EPOCH_S = 1420070400


class ClientError(RuntimeError):
    """A request got no (or a negative) answer; the message is one line for the user."""


@dataclass(frozen=True)
class CommandResult:
    command: int
    result: int  # MAV_RESULT, or -1 when no ACK arrived
    attempts: int

    @property
    def ok(self) -> bool:
        return self.result == mavlink.MAV_RESULT_ACCEPTED

    @property
    def name(self) -> str:
        return "NO_ACK" if self.result < 0 else RESULT_NAMES.get(self.result, str(self.result))


@dataclass(frozen=True)
class ParamValue:
    name: str
    value: float
    param_type: int
    index: int
    count: int


def load_signing_key(path: Path) -> bytes:
    """A key file in the shared format (mavlink_dialect.signing_key), errors as ClientError."""
    try:
        return signing_key.load_signing_key(path)
    except signing_key.SigningKeyError as exc:
        raise ClientError(str(exc)) from None


class VehicleClient:
    def __init__(
        self,
        link,
        clock,
        *,
        target_system: int = 0,
        target_component: int = 0,
        heartbeat_period_s: float = 1.0,
        command_timeout_s: float = 1.0,
        retries: int = 5,
        backoff: float = 1.5,
        link_timeout_s: float = LINK_TIMEOUT_S,
    ):
        self.link = link
        self.clock = clock
        self.target_system = target_system  # 0 = learn from the first vehicle heartbeat
        self.target_component = target_component
        self.heartbeat_period_s = heartbeat_period_s
        self.command_timeout_s = command_timeout_s
        self.retries = retries
        #: Each retry waits ``backoff`` times longer than the one before, at most 4 x the timeout.
        self.backoff = backoff
        self.seq = SequenceTracker()
        #: Missing ENVELOPE_STATUS by timestamp (catches bursts that 8-bit sequence gaps undercount).
        self.envelope_gaps = TimeGapTracker()
        self.telemetry = TelemetryState(target_system)
        self.statustexts: deque[tuple[int, str]] = deque(maxlen=200)
        #: Whole STATUSTEXTs received so far (keeps counting once ``statustexts`` is full).
        self.statustext_count = 0
        self._texts = StatusTextAssembler()
        #: fn(StatusText) for every whole STATUSTEXT (chunks joined).
        self.statustext_listeners: list[Callable] = []
        #: fn(msg) for every received message (tlog/Rerun/console printing).
        self.listeners: list[Callable] = []
        #: fn(now_s) once per pump (periodic flushes).
        self.tick_listeners: list[Callable[[float], None]] = []
        self.params: dict[str, ParamValue] = {}
        self.param_count = -1
        self._next_heartbeat_s = 0.0
        #: Clock time of the last pump that received something (-inf before the first).
        self.last_rx_s = -math.inf
        self.link_timeout_s = link_timeout_s
        #: Clock time of the last frame from the vehicle telemetry follows (-inf before the first).
        self.last_vehicle_rx_s = -math.inf
        #: None before the vehicle's first frame, then whether one arrived within link_timeout_s.
        self.link_up: bool | None = None
        #: fn(text) when the link goes down or comes back ("link 1 down", "link 1 OK").
        self.link_listeners: list[Callable[[str], None]] = []

    # ------------------------------------------------------------------ pumping
    def pump(self, timeout_s: float = 0.0) -> list:
        msgs = self.link.recv(timeout_s)
        seq_update, tel_update, listeners = self.seq.update, self.telemetry.update, self.listeners
        vehicle = self.telemetry.system
        from_vehicle = False
        for m in msgs:
            hdr = m._header
            if hdr.srcSystem == vehicle:
                from_vehicle = True
            seq_update(hdr.srcSystem, hdr.srcComponent, hdr.seq, m.__dict__.get("time_boot_ms"))
            tel_update(m)
            t = m.get_type()
            if t == "ENVELOPE_STATUS":
                self.envelope_gaps.update(m.time_boot_ms)
            elif t == "HEARTBEAT":
                self._on_heartbeat(m)
            elif t == "STATUSTEXT":
                for st in self._texts.feed(m):  # chunked texts joined
                    self.statustexts.append((st.severity, st.text))
                    self.statustext_count += 1
                    for fn in self.statustext_listeners:
                        fn(st)
            elif t == "PARAM_VALUE":
                self._on_param_value(m)
            elif t == "TIMESYNC":
                self._on_timesync(m)
            for fn in listeners:
                fn(m)
        now = self.clock.monotonic_s()
        if msgs:
            self.last_rx_s = now
        # Locked onto the vehicle within this batch: its heartbeat is a frame from it.
        self._check_link(now, from_vehicle or (not vehicle and bool(self.telemetry.system)))
        if now >= self._next_heartbeat_s:
            self._next_heartbeat_s = now + self.heartbeat_period_s
            self.send_heartbeat()
        for fn in self.tick_listeners:
            fn(now)
        return msgs

    def statustexts_since(self, count: int) -> list[str]:
        """The texts received since ``statustext_count`` was ``count`` (the newest 200 at most): a command's
        replies, also once the history is full."""
        new = min(self.statustext_count - count, len(self.statustexts))
        return [t for _, t in list(self.statustexts)[len(self.statustexts) - new:]] if new > 0 else []

    def _check_link(self, now: float, from_vehicle: bool) -> None:
        if from_vehicle:
            self.last_vehicle_rx_s = now
            if self.link_up is False:
                self._say_link("link 1 OK")
            self.link_up = True
        elif self.link_up and now - self.last_vehicle_rx_s > self.link_timeout_s:
            self.link_up = False
            self._say_link(f"link 1 down (nothing from sysid {self.telemetry.system} for {self.link_timeout_s:g} s)")

    def _say_link(self, text: str) -> None:
        log.info("%s", text)
        for fn in self.link_listeners:
            fn(text)

    def link_lost(self) -> str | None:
        """A one-line failure while the link is down, else None (also before the first frame)."""
        if self.link_up is False:
            return f"link lost: no message from the vehicle for {self.clock.monotonic_s() - self.last_vehicle_rx_s:.1f} s"
        return None

    def link_text(self) -> str:
        """The link as the status line shows it."""
        if self.link_up is None:
            return f"no link yet (received {self.seq.received})"
        q = f"{100 * self.link_quality:.2f} %  received {self.seq.received}  lost {self.seq.lost}"
        if self.link_up is False:
            return f"link DOWN {self.clock.monotonic_s() - self.last_vehicle_rx_s:.0f} s ({q})"
        return f"link {q}"

    def _on_heartbeat(self, m) -> None:
        if not is_vehicle_heartbeat(m):
            return
        if self.target_system == 0 and m.get_srcSystem() == self.telemetry.system:  # the vehicle telemetry follows
            self.target_system = m.get_srcSystem()
            self.target_component = m.get_srcComponent()

    def _on_timesync(self, m) -> None:
        """Answer a vehicle's TIMESYNC request (tc1 = our clock in ns, its ts1 echoed), as QGC and MAVSDK do.
        Answered in receive order, it also says that everything sent before it has been read: a lockstep
        SITL paced to its ground stations (GCS_PACE_S) waits for these answers."""
        if m.tc1 == 0 and m.get_srcSystem() != self.link.mav.srcSystem:
            self.send(mavlink.MAVLink_timesync_message(max(int(self.clock.monotonic_s() * 1e9), 1), m.ts1))

    def _on_param_value(self, m) -> None:
        self.params[m.param_id] = ParamValue(m.param_id, m.param_value, m.param_type, m.param_index, m.param_count)
        self.param_count = m.param_count

    def send(self, msg) -> None:
        self.link.send(msg)  # the transport's codec advances the sequence number, as pymavlink's send does

    def send_heartbeat(self) -> None:
        self.send(
            mavlink.MAVLink_heartbeat_message(
                mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE, 3
            )
        )

    def wait_message(self, match: Callable, timeout_s: float):
        """Pump until a message satisfies ``match``; None on timeout."""
        deadline = self.clock.monotonic_s() + timeout_s
        while True:
            remaining = deadline - self.clock.monotonic_s()
            for m in self.pump(max(0.0, min(remaining, 0.05))):
                if match(m):
                    return m
            if remaining <= 0:
                return None

    def wait_heartbeat(self, timeout_s: float = 10.0):
        """The first vehicle heartbeat (not a ground station's) from the vehicle followed (--target-system, or
        the one telemetry locked onto), from any vehicle while none is; ClientError on timeout."""
        def match(m) -> bool:
            if not is_vehicle_heartbeat(m):
                return False
            want = self.telemetry.system or self.target_system  # read per message: telemetry locks on the first
            return not want or m.get_srcSystem() == want

        m = self.wait_message(match, timeout_s)
        if m is None:
            want = self.telemetry.system or self.target_system
            raise ClientError(f"no heartbeat from {f'vehicle sysid {want}' if want else 'a vehicle'} within {timeout_s:g} s")
        return m

    @property
    def link_quality(self) -> float:
        return self.seq.quality

    # ------------------------------------------------------------------ commands
    def command_long(self, command: int, *params: float, timeout_s: float | None = None) -> CommandResult:
        """Send COMMAND_LONG, retransmitting (confirmation += 1) with growing waits until its COMMAND_ACK
        arrives. The vehicle runs a retransmission once and repeats its result, so a lost ACK is harmless."""
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        base_s = self.command_timeout_s if timeout_s is None else timeout_s
        for attempt in range(self.retries + 1):
            timeout_s = min(base_s * self.backoff ** attempt, 4 * base_s)
            self.send(
                mavlink.MAVLink_command_long_message(
                    self.target_system, self.target_component, command, attempt, *p
                )
            )
            ack = self.wait_message(
                lambda m: m.get_type() == "COMMAND_ACK"
                and m.command == command
                and m.result != mavlink.MAV_RESULT_IN_PROGRESS,
                timeout_s,
            )
            if ack is not None:
                return CommandResult(command, ack.result, attempt + 1)
            log.info("command %d: no ACK (attempt %d)", command, attempt + 1)
        return CommandResult(command, -1, self.retries + 1)

    def arm(self, arm: bool = True) -> CommandResult:
        return self.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0 if arm else 0.0)

    def takeoff(self, ceiling_m: float | None = None) -> CommandResult:
        return self.command_long(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, ceiling_m or 0.0)

    def set_climb_speed(self, v_mps: float) -> CommandResult:
        return self.command_long(mavlink.MAV_CMD_DO_CHANGE_SPEED, 2, v_mps, -1, 0)

    def hold(self) -> CommandResult:
        return self.command_long(mavlink.MAV_CMD_NAV_LOITER_UNLIM)

    def set_dp_target(self, dp_pa: float, tau_s: float = 0.0) -> CommandResult:
        return self.command_long(mavlink.MAV_CMD_AIRSHIP_SET_DP_TARGET, dp_pa, tau_s)

    def abort(self) -> CommandResult:
        return self.command_long(mavlink.MAV_CMD_AIRSHIP_ABORT)

    def set_message_interval(self, msg_id: int, rate_hz: float) -> CommandResult:
        """rate_hz > 0 sets the rate; 0 disables the stream; < 0 restores the default."""
        interval_us = -1 if rate_hz == 0 else (0 if rate_hz < 0 else 1e6 / rate_hz)
        return self.command_long(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, interval_us)

    def request_message(self, msg_id: int) -> CommandResult:
        return self.command_long(mavlink.MAV_CMD_REQUEST_MESSAGE, msg_id)

    # ------------------------------------------------------------------ parameters
    def param_list(self, timeout_s: float = 30.0, idle_s: float = 1.0) -> dict[str, ParamValue]:
        """PARAM_REQUEST_LIST, then re-request missing indices by PARAM_REQUEST_READ."""
        self.params.clear()
        self.param_count = -1
        self.send(mavlink.MAVLink_param_request_list_message(self.target_system, self.target_component))
        deadline = self.clock.monotonic_s() + timeout_s
        while self.clock.monotonic_s() < deadline:
            got = self.wait_message(lambda m: m.get_type() == "PARAM_VALUE", idle_s)
            if self.param_count >= 0 and len(self._param_indices()) >= self.param_count:
                return dict(self.params)
            if got is None:  # stream went quiet: ask for what is missing
                if self.param_count < 0:
                    self.send(mavlink.MAVLink_param_request_list_message(self.target_system, self.target_component))
                    continue
                have = self._param_indices()
                for i in [i for i in range(self.param_count) if i not in have][:20]:
                    self.send(
                        mavlink.MAVLink_param_request_read_message(
                            self.target_system, self.target_component, b"", i
                        )
                    )
        raise ClientError(f"parameter list incomplete: {len(self.params)} of {self.param_count}")

    def _param_indices(self) -> set[int]:
        return {p.index for p in self.params.values() if 0 <= p.index < 65535}

    def param_get(self, name: str) -> ParamValue:
        for _ in range(self.retries + 1):
            self.send(
                mavlink.MAVLink_param_request_read_message(
                    self.target_system, self.target_component, name.encode(), -1
                )
            )
            m = self.wait_message(
                lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == name, self.command_timeout_s
            )
            if m is not None:
                return self.params[name]
        raise ClientError(f"param {name}: no answer")

    def param_set(self, name: str, value: float) -> tuple[bool, ParamValue]:
        """PARAM_SET; the vehicle answers PARAM_VALUE with the value it now holds."""
        known = self.params.get(name)
        ptype = known.param_type if known else mavlink.MAV_PARAM_TYPE_REAL32
        for _ in range(self.retries + 1):
            self.send(
                mavlink.MAVLink_param_set_message(
                    self.target_system, self.target_component, name.encode(), float(value), ptype
                )
            )
            m = self.wait_message(
                lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == name, self.command_timeout_s
            )
            if m is not None:
                pv = self.params[name]
                return math.isclose(pv.value, float(value), rel_tol=1e-6, abs_tol=1e-6), pv
        raise ClientError(f"param {name}: no answer to PARAM_SET")

    # ------------------------------------------------------------------ signing
    def setup_signing(self, key: bytes, *, send_to_vehicle: bool = True, link_id: int = 0) -> None:
        """Sign everything we send from now on (MAVLink 2); optionally give the key to the vehicle."""
        if len(key) != signing_key.KEY_LEN:
            raise ClientError(f"a signing key must be {signing_key.KEY_LEN} bytes")
        timestamp = (self.clock.epoch_us() - _SIGNING_EPOCH_S * 1_000_000) // 10
        if send_to_vehicle:
            self.send(
                mavlink.MAVLink_setup_signing_message(self.target_system, self.target_component, key, timestamp)
            )
        sig = self.link.mav.signing
        sig.secret_key = key
        sig.link_id = link_id
        sig.timestamp = max(sig.timestamp, timestamp)
        sig.sign_outgoing = True
        # Telemetry from a vehicle that does not sign is still shown; what we send is signed.
        sig.allow_unsigned_callback = lambda mav, msg_id: True
