"""The fast MAVLink 2 codec of the byte links is indistinguishable from pymavlink.

Every message class of the dialect, random field values (zeros included, so the
MAVLink 2 truncation of trailing zero bytes is exercised): same wire bytes, same
message state after packing, decode round trip equal to MAVLink.decode, CRC
rejects, sequence numbers, and the pymavlink fallbacks (signing, MAVLink 1,
garbage, partial frames).
"""

from __future__ import annotations

import random
import struct

import pytest

from mavlink_dialect import mavlink
from mavlink_dialect.fastcodec import LinkCodec, factory

CLASSES = sorted(mavlink.mavlink_map.values(), key=lambda c: c.id)
_INT = {"int8_t": (-128, 127), "uint8_t": (0, 255), "int16_t": (-32768, 32767), "uint16_t": (0, 65535),
        "int32_t": (-2**31, 2**31 - 1), "uint32_t": (0, 2**32 - 1), "int64_t": (-2**63, 2**63 - 1),
        "uint64_t": (0, 2**64 - 1), "uint8_t_mavlink_version": (0, 255)}


def _f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


def _scalar(ftype: str, rnd: random.Random):
    if rnd.random() < 0.3:
        return 0.0 if ftype in ("float", "double") else 0  # zeros: truncation, sparse payloads
    if ftype == "float":
        return _f32(rnd.uniform(-1e6, 1e6))
    if ftype == "double":
        return rnd.uniform(-1e9, 1e9)
    lo, hi = _INT[ftype]
    return rnd.randint(lo, hi)


def _random_args(cls, rnd: random.Random, zeros: bool = False) -> list:
    args = []
    for name, ftype in zip(cls.fieldnames, cls.fieldtypes):
        n = cls.array_lengths[cls.ordered_fieldnames.index(name)]
        if ftype == "char":
            k = 0 if zeros else rnd.randint(0, n)
            args.append(bytes(rnd.choice(b"abcXYZ_09") for _ in range(k)))
        elif n:
            args.append([0 if zeros else _scalar(ftype, rnd) for _ in range(n)])
        else:
            args.append(0 if zeros else _scalar(ftype, rnd))
    return args


def _state(m) -> tuple:
    h = m.get_header()
    return (bytes(m.get_msgbuf()), bytes(m.get_payload()), m.get_crc(),
            (h.msgId, h.incompat_flags, h.compat_flags, h.mlen, h.seq, h.srcSystem, h.srcComponent))


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.msgname)
def test_encode_is_byte_identical_to_pymavlink_pack(cls):
    rnd = random.Random(cls.id)
    ref_mav = mavlink.MAVLink(None, srcSystem=42, srcComponent=200)
    codec = LinkCodec(mavlink.MAVLink(None, srcSystem=42, srcComponent=200))
    for k in range(12):
        args = _random_args(cls, rnd, zeros=(k == 0))
        ref_mav.seq = codec.mav.seq = (k * 37) % 256
        a, b = cls(*args), cls(*args)
        want = a.pack(ref_mav)
        got = codec.encode(b)
        assert got == want
        assert _state(b) == _state(a)
        assert codec.mav.seq == (ref_mav.seq + 1) % 256  # as MAVLink.send advances it


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.msgname)
def test_decode_round_trip_equals_mavlink_decode(cls):
    rnd = random.Random(1000 + cls.id)
    tx = mavlink.MAVLink(None, srcSystem=7, srcComponent=9)
    codec = LinkCodec(mavlink.MAVLink(None))
    for k in range(6):
        tx.seq = k * 50
        buf = cls(*_random_args(cls, rnd, zeros=(k == 0))).pack(tx)
        ref = mavlink.MAVLink(None).decode(bytearray(buf))
        got = codec.decode(buf)
        assert type(got) is type(ref) and got.get_type() == ref.get_type()
        assert got == ref and got.to_dict() == ref.to_dict()
        assert _state(got) == _state(ref) and got.get_seq() == k * 50 and got.get_srcSystem() == 7
        extra = {k: v for k, v in vars(ref).items()}
        mine = {k: v for k, v in vars(got).items() if k != "_values"}
        assert list(mine) == list(extra) and all(mine[k] == extra[k] for k in extra if k != "_header")
        if "char" not in cls.fieldtypes:  # row-batching listeners (gcs) read the values in fieldnames order
            assert got._values == tuple(getattr(ref, n) for n in cls.fieldnames)


def test_factory_equals_constructor():
    rnd = random.Random(5)
    for cls in CLASSES:
        make = factory(cls)
        if "char" in cls.fieldtypes:
            assert make is cls
            continue
        args = _random_args(cls, rnd)
        a, b = cls(*args), make(*args)
        assert type(b) is cls and b == a and list(vars(a)) == list(vars(b))
        assert all(vars(a)[k] == vars(b)[k] for k in vars(a) if k != "_header")
        assert b.get_msgId() == cls.id and b.get_type() == cls.msgname
        assert LinkCodec(mavlink.MAVLink(None)).encode(b) == a.pack(mavlink.MAVLink(None))
    hs = factory(mavlink.MAVLink_hil_sensor_message)
    assert hs(*range(15)).id == 0  # extension field default


def _frames(n: int, mav) -> list[bytes]:
    codec = LinkCodec(mav)
    out = []
    for k in range(n):
        m = mavlink.MAVLink_envelope_sensors_message(k * 100_000, k, 290.0, 291.0, 288.0, 101_700.0, 300.0,
                                                     280.0, 290.0, 300.0, 0)
        out.append(codec.encode(m))
    return out


def _parse(codec, data):
    got, bad = [], []
    codec.parse(data, got.append, lambda: bad.append(1))
    return got, len(bad)


def test_sequence_numbers_advance_and_wrap():
    mav = mavlink.MAVLink(None, 1, 1)
    mav.seq = 254
    frames = _frames(3, mav)
    assert [f[4] for f in frames] == [254, 255, 0] and mav.seq == 1
    got, _ = _parse(LinkCodec(mavlink.MAVLink(None)), b"".join(frames))
    assert [m.get_seq() for m in got] == [254, 255, 0] and [m.frame_seq for m in got] == [0, 1, 2]


def test_crc_rejects_corruption_and_parsing_continues():
    frames = _frames(3, mavlink.MAVLink(None, 1, 1))
    bad = bytearray(frames[1])
    bad[14] ^= 0x40
    codec = LinkCodec(mavlink.MAVLink(None))
    got, n_bad = _parse(codec, frames[0] + bytes(bad) + frames[2])
    assert [m.frame_seq for m in got] == [0, 2] and n_bad == 1 and codec.slow == 0


def test_partial_frames_on_a_serial_line_go_through_pymavlink():
    data = b"".join(_frames(5, mavlink.MAVLink(None, 1, 1)))
    codec = LinkCodec(mavlink.MAVLink(None))
    got = []
    for k in range(0, len(data), 17):  # reads that split frames anywhere
        got += _parse(codec, data[k:k + 17])[0]
    assert [m.frame_seq for m in got] == [0, 1, 2, 3, 4] and codec.slow > 0
    got, _ = _parse(codec, data)  # pymavlink's buffer drained: fast again
    assert len(got) == 5 and codec.fast >= 5


def test_garbage_mavlink1_and_unknown_ids_fall_back():
    mav = mavlink.MAVLink(None, 1, 1)
    f = _frames(2, mav)
    v1 = mavlink.MAVLink_heartbeat_message(1, 2, 3, 4, 5, 3).pack(mavlink.MAVLink(None, 1, 1), force_mavlink1=True)
    codec = LinkCodec(mavlink.MAVLink(None))
    codec.mav.robust_parsing = True
    got, n_bad = _parse(codec, f[0] + b"\x00\x01garbage" + v1 + f[1])
    assert [m.get_type() for m in got] == ["ENVELOPE_SENSORS", "HEARTBEAT", "ENVELOPE_SENSORS"] and n_bad == 1
    assert codec.slow == 1 and codec.fast == 1


def test_signing_links_use_pymavlink_both_ways():
    key = bytes(range(32))
    tx = mavlink.MAVLink(None, 1, 1)
    tx.signing.secret_key, tx.signing.sign_outgoing, tx.signing.link_id = key, True, 1
    codec_tx = LinkCodec(tx)
    buf = codec_tx.encode(mavlink.MAVLink_heartbeat_message(1, 2, 3, 4, 5, 3))
    assert buf[2] & 1 and len(buf) == 12 + buf[1] + 13 and tx.seq == 1
    rx = mavlink.MAVLink(None)
    rx.signing.secret_key = key
    codec_rx = LinkCodec(rx)
    got, _ = _parse(codec_rx, buf)
    assert got[0].get_type() == "HEARTBEAT" and got[0].get_signed() and codec_rx.fast == 0
    plain = LinkCodec(mavlink.MAVLink(None))
    got, _ = _parse(plain, buf)  # a signed frame on an unsigned link: pymavlink accepts it unverified
    assert got[0].get_type() == "HEARTBEAT" and plain.fast == 0 and plain.slow == 1


def test_pure_python_crc_path(monkeypatch):
    """Without fastcrc (pymavlink's own fallback) the codec uses mavlink.x25crc: same bytes, same checks."""
    from mavlink_dialect import fastcodec

    monkeypatch.setattr(fastcodec, "_mcrf4xx", None)
    codec = LinkCodec(mavlink.MAVLink(None, 3, 4))
    msg = mavlink.MAVLink_hil_actuator_controls_message(10, [0.5, 0.25] + [0.0] * 14, 128, 1)
    buf = codec.encode(msg)
    assert buf == mavlink.MAVLink_hil_actuator_controls_message(10, [0.5, 0.25] + [0.0] * 14, 128, 1).pack(
        mavlink.MAVLink(None, 3, 4))
    got = LinkCodec(mavlink.MAVLink(None)).decode(buf)
    assert got.controls[:2] == [0.5, 0.25] and got.get_crc() == msg.get_crc()
    bad = bytearray(buf)
    bad[-1] ^= 1
    assert LinkCodec(mavlink.MAVLink(None)).decode(bytes(bad)) is None
