"""Random bytes on a link: never a message, never a peer, and a flood of them is discarded unparsed.

A frame of an id the dialect does not know has no CRC_EXTRA, so its CRC cannot be checked: pymavlink hands it
over as ``MAVLink_unknown``, which about one random 40-byte datagram in 250 would pass as.
"""

import logging
import random
import socket

import pytest

from mavlink_dialect.bytelink import FLOOD_READS, FloodGuard, _ByteLink
from mavlink_dialect.fastcodec import LinkCodec
from mavlink_dialect.transport import mavlink, open_link
from mavlink_dialect.udp import starts_with_frame


def _junk(n: int, size: int = 40, seed: int = 3) -> list[bytes]:
    rnd = random.Random(seed)
    return [bytes(rnd.randrange(256) for _ in range(size)) for _ in range(n)]


def _unknown_id_frame() -> bytes:
    """A well-formed MAVLink 2 frame of message id 0xABCDEF, which no dialect here defines."""
    body = bytes((4, 0, 0, 7, 42, 1, 0xEF, 0xCD, 0xAB)) + b"\x01\x02\x03\x04"
    return b"\xfd" + body + b"\x55\xaa"


def _hb(mav=None) -> bytes:
    return bytes(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(mav or mavlink.MAVLink(None, 255, 190)))


@pytest.fixture
def sender():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    yield s
    s.close()


def _read(link, n_reads: int) -> list:
    """Receive until the link has read ``n_reads`` datagrams in all (loopback delivers every one)."""
    got = []
    for _ in range(10 * n_reads + 10):
        if link.rx_reads >= n_reads:
            break
        got += link.recv(timeout_s=1.0)
    assert link.rx_reads >= n_reads
    return got


def test_random_datagrams_decode_as_no_message_and_count_as_unknown_or_bad():
    link = _ByteLink(1, 1)
    for d in _junk(5000):
        assert link._parse(d) == []
        link._end_of_datagram()
    assert link.unknown_frames > 0 and link.bad_frames > link.unknown_frames


def test_a_frame_of_an_unknown_id_is_no_message_and_the_frame_after_it_decodes():
    codec = LinkCodec(mavlink.MAVLink(None))
    got, bad, unknown = [], [], []
    codec.parse(_unknown_id_frame(), got.append, lambda: bad.append(1))
    assert got == [] and bad == [1]  # without on_unknown: a bad frame
    codec.on_unknown = unknown.append
    codec.parse(_unknown_id_frame() + _hb(), got.append, lambda: bad.append(1))
    assert [m.get_type() for m in got] == ["HEARTBEAT"] and bad == [1]
    assert [m.get_msgbuf() for m in unknown] == [bytearray(_unknown_id_frame())]


def test_junk_never_makes_its_sender_a_udpin_peer(sender):
    link = open_link("udpin:127.0.0.1:0")
    try:
        junk = _junk(3000) + [_unknown_id_frame()] * 10
        for k in range(0, len(junk), 50):  # in batches the socket buffer always holds
            for d in junk[k:k + 50]:
                sender.sendto(d, link.address)
            assert _read(link, min(k + 50, len(junk))) == []
        assert not link.peers and link.unknown_frames >= 10 and link.bad_frames >= link.unknown_frames
        link.send(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))  # nobody to send to
        sender.settimeout(0.05)
        with pytest.raises(socket.timeout):
            sender.recv(65535)
        sender.sendto(_hb(), link.address)  # a message does make it a peer
        assert [m.get_type() for m in _read(link, len(junk) + 1)] == ["HEARTBEAT"]
        assert list(link.peers) == [sender.getsockname()]
    finally:
        link.close()


def test_an_impaired_udpin_link_judges_a_sender_by_a_valid_first_frame(sender):
    link = open_link("udpin:127.0.0.1:0?loss=0")  # impaired: parsed only when the impairment releases it
    try:
        hb = _hb()
        for d in [b"\xfd" * 40, b"\xfe" * 20, _unknown_id_frame(), hb[:-1] + bytes((hb[-1] ^ 1,))]:
            sender.sendto(d, link.address)
        assert _read(link, 4) == [] and not link.peers
        sender.sendto(hb, link.address)
        assert [m.get_type() for m in _read(link, 5)] == ["HEARTBEAT"]
        assert list(link.peers) == [sender.getsockname()]
    finally:
        link.close()


def test_starts_with_frame_checks_id_length_and_crc():
    hb = _hb()
    v1 = bytes(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(mavlink.MAVLink(None, 1, 1),
                                                                         force_mavlink1=True))
    assert starts_with_frame(hb + b"junk") and starts_with_frame(v1) and starts_with_frame(bytearray(hb) + bytes(9), 21)
    assert not starts_with_frame(hb[:-1]) and not starts_with_frame(_unknown_id_frame())
    assert not starts_with_frame(b"\x00" + hb) and not starts_with_frame(hb[:-1] + bytes((hb[-1] ^ 1,)))


def test_discard_keeping_frames_stops_at_the_first_datagram_that_begins_with_one(sender):
    link = open_link("udpin:127.0.0.1:0")
    try:
        frame = _hb()
        for d in _junk(5, size=1400) + [b"", b"\xfd" * 40, frame] + _junk(3):
            sender.sendto(d, link.address)
        assert link.discard(100, keep_frames=True) == 7 and link.discarded == 7
        assert [m.get_type() for m in link.recv(timeout_s=1.0, max_packets=1)] == ["HEARTBEAT"]
        assert link.discard(100) == 3 and link.discarded == 10  # without keep_frames: whatever is pending
    finally:
        link.close()


def test_flood_guard_discards_junk_only_past_its_budget_and_warns_once(sender, caplog):
    link = open_link("udpin:127.0.0.1:0")
    guard = FloodGuard(link, "test link", logging.getLogger("test"))
    try:
        junk = _junk(FLOOD_READS + 200, size=100, seed=5)
        for d in junk[:FLOOD_READS - 1]:
            sender.sendto(d, link.address)
        for _ in range(FLOOD_READS - 1):
            link.recv(timeout_s=1.0, max_packets=1)
            assert guard.unanswered(0.0)
        assert link.discarded == 0  # below the budget every datagram is parsed
        for d in junk[FLOOD_READS - 1:]:
            sender.sendto(d, link.address)
        sender.sendto(_hb(), link.address)
        link.recv(timeout_s=1.0, max_packets=1)
        with caplog.at_level(logging.WARNING):
            assert guard.unanswered(0.0)  # the budget's datagram: the backlog of junk goes unread
            assert link.discarded == 200 and "test link flooded: 200 datagram(s)" in caplog.text
            assert [m.get_type() for m in link.recv(timeout_s=1.0, max_packets=1)] == ["HEARTBEAT"]
            assert guard.unanswered(1.0) and caplog.text.count("flooded") == 1
        assert link.recv(timeout_s=0.02) == [] and not guard.unanswered(1.1) and guard.idle_reads == 0
    finally:
        link.close()
