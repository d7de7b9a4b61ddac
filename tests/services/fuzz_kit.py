"""Hypothesis strategies and runners that fuzz the vehicle's ground link and HIL endpoint,
at the message level (valid frames, hostile field values) and at the byte level
(random and mutated datagrams). Shared by the default tests and ``bench/fuzz_bench.py``.

Invariant after every batch: nothing changed on the vehicle (parameters, mission
profile, phase, armed) unless the batch held a request that the vehicle accepted
(an ACCEPTED COMMAND_ACK / MISSION_ACK, or a PARAM_SET of exactly that value), and
every command addressed to the vehicle got exactly one COMMAND_ACK.
"""

from __future__ import annotations

import collections
import math

from hypothesis import strategies as st

from firmware_sim.clock import ManualClock
from firmware_sim.params import PARAM_DEFS
from firmware_sim.services import GroundLink
from firmware_sim.services.params import float32_decimal
from mavlink_dialect import mavlink
from mavlink_dialect.transport import _ByteLink

M = mavlink
FLT_MAX = 3.4028234663852886e38
HOSTILE = [FLT_MAX, -FLT_MAX, math.nan, math.inf, -math.inf, 1e30, -1e30, 0.0, -0.0, 1.0, -1.0]
NAMES = [d.name for d in PARAM_DEFS]
COMMANDS = [M.MAV_CMD_COMPONENT_ARM_DISARM, M.MAV_CMD_NAV_TAKEOFF, M.MAV_CMD_MISSION_START,
            M.MAV_CMD_DO_CHANGE_SPEED, M.MAV_CMD_NAV_LOITER_UNLIM, M.MAV_CMD_AIRSHIP_SET_DP_TARGET,
            M.MAV_CMD_AIRSHIP_ABORT, M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAV_CMD_GET_MESSAGE_INTERVAL,
            M.MAV_CMD_REQUEST_MESSAGE, M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES]


class MemLink(_ByteLink):
    """A byte link over lists: ``inbox`` holds datagrams to parse, ``sent`` what the vehicle wrote."""

    def __init__(self, sysid=1, compid=1):
        super().__init__(sysid, compid)
        self.inbox: collections.deque = collections.deque()
        self.sent: list[bytes] = []

    def _write(self, buf: bytes) -> None:
        self.sent.append(bytes(buf))

    def recv(self, timeout_s: float = 0.0, max_packets: int | None = None) -> list:
        out: list = []
        n = 0
        while self.inbox and (max_packets is None or n < max_packets):
            out.extend(self._parse(self.inbox.popleft()))
            self._end_of_datagram()
            n += 1
        return out

    def close(self) -> None:
        pass


# ------------------------------------------------------------------ strategies
floats = st.one_of(st.sampled_from(HOSTILE), st.floats(width=32, allow_nan=True, allow_infinity=True))
u8 = st.integers(0, 255)
target = st.sampled_from([0, 1, 2])


def _cmd_long(g):
    return st.builds(lambda ts, tc, c, conf, p: g.command_long_encode(ts, tc, c, conf, *p), target, target,
                     st.one_of(st.sampled_from(COMMANDS), st.integers(0, 65535)), u8, st.lists(floats, min_size=7,
                                                                                               max_size=7))


def _cmd_int(g):
    i32 = st.integers(-2**31, 2**31 - 1)
    return st.builds(lambda ts, tc, fr, c, p, x, y, z: g.command_int_encode(ts, tc, fr, c, 0, 0, *p, x, y, z),
                     target, target, u8, st.one_of(st.sampled_from(COMMANDS), st.integers(0, 65535)),
                     st.lists(floats, min_size=4, max_size=4), i32, i32, floats)


def _param(g):
    name = st.one_of(st.sampled_from(NAMES), st.text("ABCDEFGHIJKLMNOPQRSTUVWXYZ_0123456789", max_size=16))
    return st.one_of(
        st.builds(lambda ts, tc, n, v, t: g.param_set_encode(ts, tc, n.encode(), v, t), target, target, name,
                  floats, st.integers(0, 10)),
        st.builds(lambda ts, tc, n, i: g.param_request_read_encode(ts, tc, n.encode(), i), target, target, name,
                  st.integers(-32768, 32767)),
        st.builds(lambda ts, tc: g.param_request_list_encode(ts, tc), target, target),
    )


def _mission(g):
    i32 = st.integers(-2**31, 2**31 - 1)
    seq = st.integers(0, 300)
    mtype = st.sampled_from([0, 0, 0, 1, 2, 255])
    return st.one_of(
        st.builds(lambda ts, tc, n, t: g.mission_count_encode(ts, tc, n, t), target, target, st.integers(0, 300),
                  mtype),
        st.builds(lambda ts, tc, s, fr, c, p, x, y, z, t: g.mission_item_int_encode(ts, tc, s, fr, c, 0, 1, *p, x, y,
                                                                                    z, t),
                  target, target, seq, u8, st.sampled_from([16, 178, 22, 0, 65535]),
                  st.lists(floats, min_size=4, max_size=4), i32, i32, floats, mtype),
        st.builds(lambda ts, tc, s, fr, c, p, x, y, z, t: g.mission_item_encode(ts, tc, s, fr, c, 0, 1, *p, x, y,
                                                                                z, t),
                  target, target, seq, u8, st.sampled_from([16, 178, 22, 0]),
                  st.lists(floats, min_size=4, max_size=4), floats, floats, floats, mtype),
        st.builds(lambda ts, tc, s, t: g.mission_request_int_encode(ts, tc, s, t), target, target, seq, mtype),
        st.builds(lambda ts, tc, s, t: g.mission_request_encode(ts, tc, s, t), target, target, seq, mtype),
        st.builds(lambda ts, tc, t: g.mission_request_list_encode(ts, tc, t), target, target, mtype),
        st.builds(lambda ts, tc, t: g.mission_clear_all_encode(ts, tc, t), target, target, mtype),
        st.builds(lambda ts, tc, r, t: g.mission_ack_encode(ts, tc, r, t), target, target, u8, mtype),
        st.builds(lambda ts, tc, s: g.mission_set_current_encode(ts, tc, s), target, target, seq),
    )


def _other(g):
    return st.one_of(
        st.builds(lambda t, a: g.heartbeat_encode(t, a, 0, 0, 0), u8, u8),
        st.builds(lambda a, b: g.timesync_encode(a, b), st.integers(-2**63, 2**63 - 1), st.integers(-2**63, 2**63 - 1)),
        st.builds(lambda ts, tc, p: g.file_transfer_protocol_encode(0, ts, tc, list(p)), target, target,
                  st.binary(min_size=251, max_size=251)),
        st.builds(lambda ts, tc, k: g.setup_signing_encode(ts, tc, list(k), 0), target, target,
                  st.binary(min_size=32, max_size=32)),
    )


def ground_messages(g):
    """One request from a ground station ``g`` (a pymavlink MAVLink codec)."""
    return st.one_of(_cmd_long(g), _cmd_int(g), _param(g), _mission(g), _other(g))


def mutated(frames: st.SearchStrategy) -> st.SearchStrategy:
    """Datagrams made from valid frames by flipping, cutting, inserting or joining bytes, or pure noise."""
    def flip(b, i, bit):
        b = bytearray(b)
        b[i % len(b)] ^= 1 << bit
        return bytes(b)

    return st.one_of(
        st.binary(max_size=300),
        st.just(b"\xfd"), st.just(b"\xfe"),
        st.builds(lambda f, i, bit: flip(f, i, bit), frames, st.integers(0, 400), st.integers(0, 7)),
        st.builds(lambda f, n: f[: n % max(1, len(f))], frames, st.integers(0, 400)),
        st.builds(lambda f, i, j: f[: i % len(f)] + j + f[i % len(f):], frames, st.integers(0, 400),
                  st.binary(min_size=1, max_size=8)),
    )


# ------------------------------------------------------------------ the ground-link runner
class GroundFuzz:
    """One vehicle (svc_kit.FakeVehicle by default), its GroundLink over a MemLink, and a GCS codec."""

    def __init__(self, vehicle=None):
        from svc_kit import FakeVehicle

        self.vehicle = vehicle or FakeVehicle()
        self.clock = ManualClock()
        self.mem = MemLink()
        self.link = GroundLink(None, self.vehicle, clock=self.clock, link=self.mem)
        self.gcs = M.MAVLink(None, srcSystem=255, srcComponent=190)
        self.rx = M.MAVLink(None)
        self.rx.robust_parsing = True
        self.time_us = 0
        self.batches = 0

    def snapshot(self):
        v = self.vehicle
        return v.params.values(), v.profile, v.phase, v.armed

    def _step(self, n=3):
        for _ in range(n):
            self.time_us += 10_000
            if hasattr(self.vehicle, "time_us"):
                self.vehicle.time_us = self.time_us
            self.clock.advance(0.01)
            self.link.service(self.time_us)

    def _replies(self):
        out = []
        for buf in self.mem.sent:
            out += [m for m in self.rx.parse_buffer(buf) or [] if m.get_type() != "BAD_DATA"]
        self.mem.sent.clear()
        return out

    def run_messages(self, msgs) -> None:
        """Send ``msgs`` (one datagram each), service, check the invariant; raises AssertionError."""
        before = self.snapshot()
        self._replies()
        for m in msgs:
            self.mem.inbox.append(bytes(m.pack(self.gcs)))
        self._step()
        self._check(before, msgs, self._replies())

    def run_bytes(self, datagrams) -> None:
        """Send raw datagrams: no valid request among them, so nothing may change."""
        before = self.snapshot()
        self._replies()
        self.mem.inbox.extend(datagrams)
        self._step()
        replies = self._replies()
        accepted = [m for m in replies if _accepting(m)]
        assert self.snapshot() == before or accepted, "state changed on noise"
        self.probe()

    def probe(self) -> None:
        """The link still answers: one ACK for one harmless command."""
        self.mem.inbox.append(bytes(self.gcs.command_long_encode(
            1, 1, M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 0, 1, 0, 0, 0, 0, 0, 0).pack(self.gcs)))
        self._step(1)
        acks = [m for m in self._replies() if m.get_type() == "COMMAND_ACK"
                and m.command == M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES]
        assert len(acks) == 1

    def _check(self, before, msgs, replies) -> None:
        self.batches += 1
        addressed = collections.Counter(
            m.command for m in msgs if m.get_type() in ("COMMAND_LONG", "COMMAND_INT")
            and m.target_system in (0, 1) and m.target_component in (0, 1))
        acks = collections.Counter(m.command for m in replies if m.get_type() == "COMMAND_ACK")
        assert acks == addressed, (addressed, acks)
        after = self.snapshot()
        if after == before:
            return
        params_b, params_a = before[0], after[0]
        sets = {(m.param_id, float32_decimal(m.param_value)) for m in msgs if m.get_type() == "PARAM_SET"}
        for name, v in params_a.items():
            if v != params_b[name]:
                assert (name, v) in sets, f"{name} changed to {v} without a PARAM_SET of that value"
        if after[1:] != before[1:]:
            assert any(_accepting(m) for m in replies), "mission/phase/armed changed without an accepted request"


def _accepting(m) -> bool:
    t = m.get_type()
    return (t == "COMMAND_ACK" and m.result == M.MAV_RESULT_ACCEPTED) or (
        t == "MISSION_ACK" and m.type == M.MAV_MISSION_ACCEPTED)


# ------------------------------------------------------------------ the HIL runner
def hil_messages(p):
    """One plant -> firmware message from codec ``p``, any field values."""
    return st.one_of(
        st.builds(lambda t, f: p.hil_sensor_encode(t, *f, 0x1FFF, 0), st.integers(0, 2**64 - 1),
                  st.lists(floats, min_size=13, max_size=13)),
        st.builds(lambda t, la, lo, alt, vd: p.hil_gps_encode(t, 3, la, lo, alt, 100, 100, 0, 0, 0, vd, 0, 10),
                  st.integers(0, 2**64 - 1), st.integers(-2**31, 2**31 - 1), st.integers(-2**31, 2**31 - 1),
                  st.integers(-2**31, 2**31 - 1), st.integers(-32768, 32767)),
        st.builds(lambda t, s, f, fl: p.envelope_sensors_encode(t, s, *f, fl), st.integers(0, 2**64 - 1),
                  st.integers(0, 2**32 - 1), st.lists(floats, min_size=_ENV_FLOATS, max_size=_ENV_FLOATS), u8),
        st.builds(lambda h: p.heartbeat_encode(h, 0, 0, 0, 0), u8),
    )


_ENV_FLOATS = len([f for f in M.MAVLink_envelope_sensors_message.fieldnames
                   if f not in ("time_usec", "frame_seq", "flags")])


class HilFuzz:
    """The SITL's HIL endpoint over a MemLink (no plant): the vehicle waits disarmed."""

    def __init__(self):
        from firmware_sim.app import Sitl, SitlConfig

        self.sitl = Sitl(SitlConfig(manual=True, gcs_urls=[], until_done=False))
        self.sitl._free_run = True  # never pace to the wall clock: frame times here are arbitrary
        self.mem = MemLink()
        self.sitl.hil.link = self.mem
        self.plant = M.MAVLink(None, srcSystem=1, srcComponent=200)

    def snapshot(self):
        v = self.sitl.vehicle
        return v.params.values(), v.profile, v.phase, v.armed

    def feed(self, datagrams) -> None:
        before = self.snapshot()
        self.mem.inbox.extend(datagrams)
        self.sitl.hil.handle(self.mem.recv())
        assert self.snapshot() == before
        self.mem.sent.clear()

    def close(self) -> None:
        self.sitl.close()
