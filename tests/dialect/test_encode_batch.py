"""LinkCodec.encode_batch (the byte links' send_many) gives exactly the bytes of encode, message by message."""

from __future__ import annotations

import random

from mavlink_dialect import mavlink
from mavlink_dialect.fastcodec import LinkCodec
from mavlink_dialect.transport import MAX_BATCH_BYTES, open_link
from test_fastcodec import CLASSES, _random_args


def _codec(seq: int) -> LinkCodec:
    codec = LinkCodec(mavlink.MAVLink(None, srcSystem=42, srcComponent=200))
    codec.mav.seq = seq
    return codec


def test_batch_bytes_sequence_and_counters_equal_encode_for_every_class():
    rnd = random.Random(7)
    msgs = [cls(*_random_args(cls, rnd, zeros=(k % 5 == 0))) for k, cls in enumerate(CLASSES * 2)]
    ref, batch = _codec(250), _codec(250)  # the sequence number wraps inside the batch
    want = [ref.encode(m) for m in msgs]
    assert batch.encode_batch(msgs[:3]) == want[:3]  # first use of a class goes through encode
    assert batch.encode_batch(msgs[3:]) == want[3:]
    for attr in ("seq", "total_packets_sent", "total_bytes_sent"):
        assert getattr(batch.mav, attr) == getattr(ref.mav, attr), attr


def test_batch_leaves_known_messages_unmarked_and_signing_goes_through_pymavlink():
    hb = mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)
    codec = _codec(0)
    codec.encode(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))  # the class is known from now on
    codec.encode_batch([hb])
    assert hb.get_msgbuf() == bytearray()  # as built: sent, not kept
    signed, ref = _codec(3), _codec(3)
    for c in (signed, ref):
        c.mav.signing.secret_key = bytes(range(32))
        c.mav.signing.sign_outgoing = True
        c.mav.signing.timestamp = 1
    assert signed.encode_batch([hb, hb]) == [ref.encode(hb), ref.encode(hb)]


def test_send_many_splits_at_the_mtu_and_sends_nothing_for_no_messages():
    server = open_link("udpin:127.0.0.1:0")
    client = open_link(f"udpout:127.0.0.1:{server.address[1]}")
    sizes = []
    client.on_bytes = lambda b, d: sizes.append(len(b))
    try:
        client.send_many([])
        hs = [mavlink.MAVLink_hil_sensor_message(k + 1, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14) for k in range(40)]
        client.send_many(hs)
        assert len(sizes) == 40 and sum(sizes) > MAX_BATCH_BYTES
        got, datagrams = [], 0
        while len(got) < 40:
            msgs = server.recv(timeout_s=1.0, max_packets=1)
            assert msgs, "a datagram went missing"
            got += msgs
            datagrams += 1
        assert [m.time_usec for m in got] == list(range(1, 41)) and datagrams == server.rx_reads == 2
    finally:
        server.close()
        client.close()
