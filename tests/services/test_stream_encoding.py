"""Every streamed message leaves a byte link as exactly the bytes pymavlink would send.

On a byte link the streams pack payloads straight from the telemetry snapshot (no message objects);
here the same vehicle is streamed twice, once that way and once as pymavlink messages packed by
``msg.pack(mav)``, every stream due on every tick, over snapshots with ordinary, extreme, NaN, infinite
and missing values. The datagrams must be identical, and so must what each side refused to build.
"""

from __future__ import annotations

import dataclasses
import math
import random

from fuzz_kit import MemLink
from svc_kit import ARMED, ASCENT, HOLD, IDLE, FakeVehicle

from firmware_sim.clock import ManualClock
from firmware_sim.services import GroundLink
from firmware_sim.services.streams import DEFAULT_INTERVALS_US, MIN_INTERVAL_US, Streams
from mavlink_dialect import mavlink
from mavlink_dialect.fastcodec import Packed
from mavlink_dialect.transport import InprocHub

M = mavlink
_FLOATS = [f.name for f in dataclasses.fields(FakeVehicle().telemetry()) if f.type == "float"]
_ODD = [math.nan, math.inf, -math.inf, 0.0, -0.0, 1e30, -1e30, 3.4e38, None]


class _PymavlinkLink(MemLink):
    """A byte link that packs with pymavlink itself (``msg.pack``, then the sequence as ``MAVLink.send``)."""

    def __init__(self):
        super().__init__()
        mav = self.mav

        def encode(msg):
            buf = bytes(msg.pack(mav))
            mav.seq = (mav.seq + 1) & 0xFF
            return buf

        self.codec.encode = encode


def _snapshot(rnd: random.Random, tel):
    values = {}
    for name in _FLOATS:
        r = rnd.random()
        values[name] = rnd.choice(_ODD) if r < 0.15 else getattr(tel, name) * rnd.uniform(0.5, 1.5)
    values["alarms"] = rnd.choice([0, 1, 0x40, 0xFFFF, 0x1FFFF])
    values["phase"] = rnd.choice([IDLE, ARMED, ASCENT, HOLD, 5])
    values["armed"] = values["phase"] != IDLE
    values["loop_overruns"] = rnd.choice([0, 3, 5000])
    values["sensors_healthy"] = rnd.random() < 0.8
    values["mission_seq_current"] = rnd.choice([1, 3, 7])
    values["mission_seq_reached"] = rnd.choice([-1, 1, 5])
    ck = rnd.choice([None, tuple(rnd.randint(20000, 33000) for _ in range(96)),
                     tuple(rnd.randint(-5, 70000) for _ in range(40))])
    values.update(film_map_ck=ck, film_map_rows=8 if ck else 0, film_map_cols=12 if ck else 0)
    return dataclasses.replace(tel, **values)


def _streamed(link, snapshots, fast: bool):
    vehicle = FakeVehicle()
    vehicle.film_map = (8, 12, tuple(range(28000, 28096)))
    clock = ManualClock()
    gl = GroundLink(None, vehicle, clock=clock, link=link)
    gl.streams = Streams(gl, fast=fast)
    for msg_id in DEFAULT_INTERVALS_US:
        assert gl.streams.set_interval(msg_id, MIN_INTERVAL_US)[0] == M.MAV_RESULT_ACCEPTED
    base = vehicle.telemetry
    t_us = 0
    for tel in snapshots:
        t_us += 10_000
        vehicle.time_us = t_us
        vehicle._phase = tel.phase
        vehicle.telemetry = lambda tel=tel: dataclasses.replace(base(), **{
            f.name: getattr(tel, f.name) for f in dataclasses.fields(tel) if f.name != "time_us"})
        clock.advance(0.01)
        gl.service(t_us)
    return link.sent, gl.stats.get("tx_build_failed", 0)


def test_streamed_bytes_are_pymavlinks_bytes():
    rnd = random.Random(12)
    tel0 = FakeVehicle().telemetry()
    snapshots = [tel0] * 3 + [_snapshot(rnd, tel0) for _ in range(200)]
    fast_link, ref_link = MemLink(), _PymavlinkLink()
    got, got_failed = _streamed(fast_link, snapshots, fast=True)
    want, want_failed = _streamed(ref_link, snapshots, fast=False)
    assert got_failed == want_failed > 0  # some odd snapshots cannot be streamed (int(round(nan)) ...)
    assert len(got) == len(want) > 200
    for k, (a, b) in enumerate(zip(got, want)):
        assert a == b, f"datagram {k} differs"
    ids = set()
    for datagram in want:
        for m in M.MAVLink(None).parse_buffer(datagram) or []:
            ids.add(m.get_msgId())
    assert ids >= set(DEFAULT_INTERVALS_US)  # every stream was compared


def test_byte_links_stream_packed_payloads_and_message_links_messages():
    fast = GroundLink(None, FakeVehicle(), clock=ManualClock(), link=MemLink())
    assert isinstance(fast.streams._envelope_status(fast.telemetry()), Packed)
    slow = GroundLink("inproc:x", FakeVehicle(), clock=ManualClock(), hub=InprocHub())
    msg = slow.streams._envelope_status(slow.telemetry())
    assert isinstance(msg, M.MAVLink_envelope_status_message) and msg.dp_pa == 480.0


def test_a_packed_message_on_a_signing_link_is_signed_like_its_message():
    link = MemLink()
    link.mav.signing.secret_key = bytes(range(32))
    link.mav.signing.sign_outgoing = True
    gl = GroundLink(None, FakeVehicle(), clock=ManualClock(), link=link)
    packed = Streams(gl, fast=True)._envelope_status(gl.telemetry())
    ref = Streams(gl, fast=False)._envelope_status(gl.telemetry())
    ref_mav = M.MAVLink(None)
    assert packed.message().pack(ref_mav) == ref.pack(ref_mav)  # the same message, floats as float32
    buf = link.codec.encode(packed)
    rx = M.MAVLink(None)
    rx.signing.secret_key = bytes(range(32))
    m = rx.parse_buffer(buf)[0]
    assert m.get_type() == "ENVELOPE_STATUS" and m.get_signed() and m.dp_pa == 480.0
