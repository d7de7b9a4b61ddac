"""The GCS's receive path (transport + fastcodec) decodes exactly what pymavlink decodes,
and the tlog reader does too."""

from __future__ import annotations

import socket

from gcs.tlog import read_tlog
from mavlink_dialect.fastcodec import LinkCodec
from mavlink_dialect import mavlink
from mavlink_dialect.transport import open_link


def _samples():
    return [
        mavlink.MAVLink_envelope_status_message(123456, *[float(i) * 1.5 for i in range(17)], 5, 3),
        mavlink.MAVLink_heartbeat_message(34, 0, 129, 4, 4, 3),
        mavlink.MAVLink_global_position_int_message(1000, 244461000, 1180678000, 20000000, 20000000, 0, 0, -100, 0),
        mavlink.MAVLink_vfr_hud_message(0, 0, 0, 0, 20000.0, 1.0),
        mavlink.MAVLink_sys_status_message(0, 0, 0, 100, 0, 0, -1, 0, 0, 0, 0, 0, 0),
        mavlink.MAVLink_command_ack_message(400, 0, 0, 0, 255, 190),
        mavlink.MAVLink_statustext_message(6, b"ceiling reached"),  # string: slow path
        mavlink.MAVLink_film_temperature_map_message(5000, 8, 12, list(range(25000, 25096))),  # array: slow path
    ]


def test_fast_decode_equals_pymavlink():
    mav = mavlink.MAVLink(None, 7, 9)
    dec = LinkCodec(mavlink.MAVLink(None))
    for m in _samples():
        buf = bytes(m.pack(mav))
        ref = mavlink.MAVLink(None).decode(bytearray(buf))
        got = dec.decode(buf)
        assert got.get_type() == ref.get_type() and got.to_dict() == ref.to_dict()
        assert (got.get_srcSystem(), got.get_srcComponent(), got.get_seq()) == (7, 9, ref.get_seq())
        assert got.get_msgbuf() == ref.get_msgbuf()
        bad = bytearray(buf)
        bad[12] ^= 0xFF
        assert dec.decode(bytes(bad)) is None  # CRC catches corruption


def test_tlog_reader_decodes_every_record(tmp_path):
    import struct

    mav = mavlink.MAVLink(None, 1, 1)
    path = tmp_path / "t.tlog"
    with open(path, "wb") as f:
        for k, m in enumerate(_samples()):
            f.write(struct.pack(">Q", 1_700_000_000_000_000 + k) + bytes(m.pack(mav)))
    got = list(read_tlog(path))
    assert [m.get_type() for _, m in got] == [m.get_type() for m in _samples()]
    assert [t for t, _ in got] == [1_700_000_000_000_000 + k for k in range(len(_samples()))]


def test_fast_link_over_udp_mixed_datagrams():
    link = open_link("udpin:127.0.0.1:0", source_system=255, source_component=190)
    seen = []
    link.on_bytes = lambda buf, d: seen.append(d)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    mav = mavlink.MAVLink(None, 1, 1)
    try:
        frames = [bytes(m.pack(mav)) for m in _samples()]
        for f in frames:
            tx.sendto(f, link.address)
        tx.sendto(b"".join(frames[:3]), link.address)  # several frames in one datagram
        tx.sendto(b"\x00garbage" + frames[0], link.address)
        got = []
        for _ in range(50):
            got += link.recv(0.02)
            if len(got) >= len(frames) + 4:
                break
        types = [m.get_type() for m in got]
        assert types[: len(frames)] == [m.get_type() for m in _samples()]
        assert types.count("ENVELOPE_STATUS") == 3
        assert link.codec.fast > 0 and link.codec.slow > 0
        assert seen.count("in") == len(got)
        assert link.peers  # udpin learnt the sender
    finally:
        tx.close()
        link.close()
