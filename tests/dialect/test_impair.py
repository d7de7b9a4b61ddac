"""Link URLs: datagram framing, read budget, and seeded impairment options."""

import socket

import pytest

from mavlink_dialect.impair import Impairer, Impairment, parse_impairment, ImpairmentError
from mavlink_dialect.transport import LinkError, mavlink, open_link


class Clock:
    def __init__(self):
        self.t = 0.0

    def monotonic_s(self):
        return self.t


def _hb(mav):
    return bytes(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(mav))


@pytest.fixture
def udp():
    server = open_link("udpin:127.0.0.1:0")
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    raw.bind(("127.0.0.1", 0))
    yield server, raw
    server.close()
    raw.close()


def _recv_all(link, n_expected, tries=200):
    got = []
    for _ in range(tries):
        got += link.recv(timeout_s=0.01)
        if len(got) >= n_expected:
            break
    return got


def test_truncated_datagram_never_eats_the_next_one(udp):
    server, raw = udp
    mav = mavlink.MAVLink(None, 9, 1)
    frame = _hb(mav)
    for junk in (frame[:7], b"\xfd", frame[:-1]):
        raw.sendto(junk, server.address)
        raw.sendto(_hb(mav), server.address)
    got = _recv_all(server, 3)
    assert [m.get_type() for m in got] == ["HEARTBEAT"] * 3
    assert server.truncated == 3


def test_recv_reads_at_most_the_budget_of_datagrams(udp):
    server, raw = udp
    mav = mavlink.MAVLink(None, 9, 1)
    for _ in range(50):
        raw.sendto(_hb(mav), server.address)
    first = []
    for _ in range(100):  # wait until something is pending, then read once with a budget
        first = server.recv(timeout_s=0.01, max_packets=8)
        if first:
            break
    assert 1 <= len(first) <= 8
    rest = _recv_all(server, 50 - len(first))
    assert len(first) + len(rest) == 50


@pytest.mark.parametrize("query, message", [
    ("loss=1.5", "expected 0..1"),
    ("latency_ms=-1", ">= 0"),
    ("jitter_ms=nan", "finite"),
    ("bw_bps=0", "> 0"),
    ("seed=x", "integer"),
    ("los=0.1", "unknown link option"),
    ("loss", "NAME=VALUE"),
    ("loss=0.1&loss=0.2", "twice"),
])
def test_bad_options_are_one_line_errors(query, message):
    with pytest.raises(LinkError) as err:
        open_link(f"udpout:127.0.0.1:9?{query}", clock=Clock())
    assert message in str(err.value) and "\n" not in str(err.value)


def test_time_options_need_a_clock_and_inproc_takes_none():
    with pytest.raises(LinkError, match="clock"):
        open_link("udpout:127.0.0.1:9?latency_ms=10")
    from mavlink_dialect.transport import InprocHub

    with pytest.raises(LinkError, match="byte link"):
        open_link("inproc:x?loss=0.1", hub=InprocHub())


def test_options_parse_with_either_separator():
    a = parse_impairment("loss=0.3&latency_ms=200&jitter_ms=20&dup=0.01&reorder=0.01&bw_bps=57600&seed=1")
    b = parse_impairment("loss=0.3,latency_ms=200,jitter_ms=20,dup=0.01,reorder=0.01,bw_bps=57600,seed=1")
    assert a == b == Impairment(0.3, 200.0, 20.0, 0.01, 0.01, 57600.0, 1)
    with pytest.raises(ImpairmentError):
        parse_impairment("dup=2")


def _run(imp, n=2000, dt=0.001):
    clock = Clock()
    q = Impairer(imp, "tx")
    out = []
    for i in range(n):
        clock.t = i * dt
        q.push(i.to_bytes(4, "little"), clock.t)
        out += [int.from_bytes(b, "little") for b in q.due(clock.t)]
    clock.t += 10.0
    out += [int.from_bytes(b, "little") for b in q.due(clock.t)]
    return out, q.stats


def test_loss_dup_reorder_are_seeded_and_near_their_rates():
    out, st = _run(Impairment(loss=0.3, dup=0.05, reorder=0.05, seed=7))
    again, _ = _run(Impairment(loss=0.3, dup=0.05, reorder=0.05, seed=7))
    other, _ = _run(Impairment(loss=0.3, dup=0.05, reorder=0.05, seed=8))
    assert out == again and out != other
    assert 0.25 < st["dropped"] / 2000 < 0.35
    assert 0.02 < st["duplicated"] / 1400 < 0.08 and st["reordered"] > 20
    assert any(b < a for a, b in zip(out, out[1:]))  # some arrive out of order
    assert len(out) == 2000 - st["dropped"] + st["duplicated"]


def test_latency_and_jitter_follow_the_injected_clock():
    q = Impairer(Impairment(latency_ms=200, jitter_ms=20, seed=1), "tx")
    q.push(b"x", 1.0)
    assert q.due(1.17) == [] and q.due(1.221) == [b"x"]


def test_bandwidth_cap_serialises_and_drops_beyond_a_second_of_queue():
    q = Impairer(Impairment(bw_bps=8000), "tx")  # 1000 bytes/s
    for _ in range(30):
        q.push(bytes(100), 0.0)  # 3 s worth at once
    assert q.stats["overflow"] == 19  # 11 fit in the first second of queue (0 .. 1.0 s)
    assert len(q.due(0.55)) == 5 and len(q.due(2.0)) == 6


def test_udp_link_with_latency_delivers_on_the_clock(udp):
    server, _ = udp
    clock = Clock()
    client = open_link(f"udpout:127.0.0.1:{server.address[1]}?latency_ms=200", clock=clock)
    try:
        client.send(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
        assert server.recv(timeout_s=0.05) == []
        clock.t = 0.2
        client.recv()  # any call on the link sends what is due
        assert [m.get_type() for m in _recv_all(server, 1)] == ["HEARTBEAT"]
        assert client.impair_stats["tx"]["packets"] == 1
    finally:
        client.close()


def test_serial_link_takes_the_options_too():
    import os
    import select

    master, slave = os.openpty()
    clock = Clock()
    link = open_link(f"serial:{os.ttyname(slave)}:115200?dup=1&latency_ms=100&seed=2", clock=clock)
    try:
        os.write(master, _hb(mavlink.MAVLink(None, 2, 1)))
        got = []
        for _ in range(100):  # bytes reach the link; delivery waits for the clock
            got += link.recv(timeout_s=0.01)
            if link._imp_rx and len(link._imp_rx):
                break
        assert got == []
        clock.t = 0.1
        got = link.recv()
        assert [m.get_type() for m in got] == ["HEARTBEAT", "HEARTBEAT"]  # duplicated
        link.send(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
        assert select.select([master], [], [], 0.05)[0] == []  # delayed
        clock.t = 0.2
        link.recv()
        assert select.select([master], [], [], 1.0)[0] == [master]
    finally:
        link.close()
        os.close(master)
        os.close(slave)
