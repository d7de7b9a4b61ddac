"""Transports picked by URL: in-process, UDP, serial (the plant<->firmware boundary among them)."""

import os
import socket
import time

import pytest

from mavlink_dialect.transport import InprocHub, LinkError, open_link, mavlink


def _hil_sensor():
    return mavlink.MAVLink_hil_sensor_message(
        1000, 0, 0, -9.8, 0, 0, 0, 0, 0, 0, 1013.25, 5.0, 0.0, 15.0, 0x1FFF, id=3
    )


def test_inproc_keeps_message_id_and_source_even_when_a_field_is_named_id():
    hub = InprocHub()
    a = open_link("inproc:hil", hub=hub, source_system=7, source_component=9)
    b = open_link("inproc:hil", hub=hub)
    a.send(_hil_sensor())
    (msg,) = b.recv()
    assert msg.get_msgId() == mavlink.MAVLINK_MSG_ID_HIL_SENSOR and msg.id == 3
    assert (msg.get_srcSystem(), msg.get_srcComponent()) == (7, 9)


def test_udp_pair_on_ephemeral_port_round_trip():
    server = open_link("udpin:127.0.0.1:0", source_system=1)
    client = open_link(f"udpout:127.0.0.1:{server.address[1]}", source_system=255)
    try:
        client.send(_hil_sensor())
        got = server.recv(timeout_s=1.0)
        assert [m.get_type() for m in got] == ["HIL_SENSOR"] and got[0].diff_pressure == pytest.approx(5.0)
        server.send(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))  # udpin answers who spoke
        assert client.recv(timeout_s=1.0)[0].get_srcSystem() == 1
    finally:
        server.close()
        client.close()


def test_serial_over_a_pty_parses_frames_and_skips_garbage():
    master, slave = os.openpty()
    link = open_link(f"serial:{os.ttyname(slave)}:115200")
    try:
        os.write(master, b"\x00garbage" + _hil_sensor().pack(mavlink.MAVLink(None, 2, 1)))
        deadline, got = time.monotonic() + 2.0, []
        while not got and time.monotonic() < deadline:
            got = link.recv(timeout_s=0.1)
        assert got and got[0].get_type() == "HIL_SENSOR"
    finally:
        link.close()
        os.close(master)
        os.close(slave)


@pytest.mark.parametrize("url", ["tcp:127.0.0.1:5760", "udpin:127.0.0.1", "udpout:host:notaport", "udpout:127.0.0.1:0",
                                 "udpout:127.0.0.1:65536", "serial:", "nonsense"])
def test_bad_urls_raise_one_line_link_error(url):
    with pytest.raises(LinkError) as err:
        open_link(url)
    assert "\n" not in str(err.value)


def test_udp_recv_one_datagram_per_call_leaves_the_rest_pending():
    server = open_link("udpin:127.0.0.1:0")
    client = open_link(f"udpout:127.0.0.1:{server.address[1]}", source_system=255)
    try:
        client.send_many([_hil_sensor(), _hil_sensor()])  # one datagram, two messages
        client.send(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))  # a second datagram
        first = server.recv(timeout_s=1.0, max_packets=1)  # a wait long enough to happen in the kernel
        assert [m.get_type() for m in first] == ["HIL_SENSOR", "HIL_SENSOR"] and server.rx_reads == 1
        assert [m.get_type() for m in server.recv(timeout_s=1.0, max_packets=1)] == ["HEARTBEAT"]
        assert server.recv() == [] and server.rx_reads == 2
    finally:
        server.close()
        client.close()


@pytest.mark.parametrize("timeout_s", [0.0, 0.002, 0.05])
def test_udp_recv_with_nothing_pending_returns_empty_after_its_wait(timeout_s):
    link = open_link("udpin:127.0.0.1:0")
    try:
        t0 = time.monotonic()
        assert link.recv(timeout_s=timeout_s) == [] and link.recv(timeout_s=timeout_s, max_packets=1) == []
        assert time.monotonic() - t0 >= 2 * timeout_s  # it waited (an upper bound would be a speed test)
        assert link.rx_reads == 0
    finally:
        link.close()


def test_udp_spin_reads_what_arrives_while_watching_and_backs_off_from_a_slow_peer():
    from mavlink_dialect import transport

    server = open_link("udpin:127.0.0.1:0")
    client = open_link(f"udpout:127.0.0.1:{server.address[1]}", source_system=255)
    try:
        server.spin_s = 0.001
        client.send(_hil_sensor())
        assert [m.get_type() for m in server.recv(timeout_s=1.0, max_packets=1)] == ["HIL_SENSOR"]
        assert server._spin_misses == 0 and server.rx_reads == 1
        for k in range(transport.SPIN_MISSES):  # nothing comes: each watch misses, then the wait sleeps
            assert server.recv(timeout_s=0.01, max_packets=1) == []
        assert server._spin_skip == transport.SPIN_BACKOFF and server._spin_misses == 0
        client.send(_hil_sensor())  # backed off: the kernel wait still reads it
        assert [m.get_type() for m in server.recv(timeout_s=1.0, max_packets=1)] == ["HIL_SENSOR"]
        assert server._spin_skip == transport.SPIN_BACKOFF - 1
    finally:
        server.close()
        client.close()


def test_lockstep_spin_only_when_the_process_may_use_more_than_one_cpu(monkeypatch):
    from mavlink_dialect import transport

    monkeypatch.setattr(transport.os, "sched_getaffinity", lambda pid: {0}, raising=False)
    assert transport.lockstep_spin_s() == 0.0  # taskset -c N: the peer needs the CPU a watcher would hold
    monkeypatch.setattr(transport.os, "sched_getaffinity", lambda pid: {0, 1}, raising=False)
    assert transport.lockstep_spin_s() == transport.LOCKSTEP_SPIN_S
    udp, pair = open_link("udpin:127.0.0.1:0"), InprocHub()
    try:
        transport.watch_for_lockstep(udp)
        assert udp.spin_s == transport.LOCKSTEP_SPIN_S
        inproc = open_link("inproc:x", hub=pair)
        transport.watch_for_lockstep(inproc)  # nothing to watch: the link is left as it is
        assert not hasattr(inproc, "spin_s")
    finally:
        udp.close()


def test_udp_garbage_datagram_is_read_counted_and_yields_no_message():
    import socket

    link = open_link("udpin:127.0.0.1:0")
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        raw.sendto(b"\xfd\x05garbage", link.address)  # starts like a frame, ends inside it
        raw.sendto(_hil_sensor().pack(mavlink.MAVLink(None, 2, 1)), link.address)
        assert link.recv(timeout_s=1.0, max_packets=1) == [] and link.rx_reads == 1
        (msg,) = link.recv(timeout_s=1.0, max_packets=1)  # the partial frame did not eat the next datagram
        assert msg.get_type() == "HIL_SENSOR" and link.truncated == 1
    finally:
        raw.close()
        link.close()


@pytest.mark.parametrize("baud", ["0", "1", "49", "4000001", "2147483648", "9" * 40, "9" * 5000])
def test_serial_baud_out_of_range_is_one_line_link_error(baud):
    master, slave = os.openpty()
    try:
        with pytest.raises(LinkError) as err:
            open_link(f"serial:{os.ttyname(slave)}:{baud}")
        assert "\n" not in str(err.value) and "baud" in str(err.value)
    finally:
        os.close(master)
        os.close(slave)


def test_serial_hang_up_raises_link_error_from_recv_and_send():
    master, slave = os.openpty()
    link = open_link(f"serial:{os.ttyname(slave)}:115200")
    try:
        os.close(master)  # the far end goes away mid-run
        with pytest.raises(LinkError, match="serial link lost") as err:
            link.recv(timeout_s=0.05)
        assert "\n" not in str(err.value)
        with pytest.raises(LinkError, match="serial link lost"):
            link.send(_hil_sensor())
    finally:
        link.close()
        os.close(slave)


def _heartbeat_bytes():
    return bytes(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(mavlink.MAVLink(None, 255, 190)))


def test_udpin_peers_are_bounded_decodable_newest_first_and_expire():
    from mavlink_dialect import transport

    server = open_link("udpin:127.0.0.1:0")
    addr = server.address
    hb = _heartbeat_bytes()
    socks = []
    try:
        def one_shot(data):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.bind(("127.0.0.1", 0))
            socks.append(s)
            s.sendto(data, addr)
            while not server.recv(timeout_s=1.0, max_packets=1) and server.rx_reads < len(socks):
                pass
            return s.getsockname()

        garbage = [one_shot(b"\x00not mavlink at all") for _ in range(3)]
        assert not server.peers  # nothing decodable yet: nobody to answer
        gcs = one_shot(hb)
        strays = [one_shot(hb) for _ in range(3 * transport.MAX_PEERS)]
        assert len(server.peers) == transport.MAX_PEERS
        assert list(server.peers)[::-1] == strays[::-1][:transport.MAX_PEERS]  # newest first
        assert gcs not in server.peers and not set(garbage) & set(server.peers)
        # a peer that keeps talking stays; the others expire after PEER_TTL_READS datagrams
        talker = socks[-1]
        for _ in range(transport.PEER_TTL_READS + transport.PEER_TTL_READS // 8 + 2):
            talker.sendto(hb, addr)
            server.recv(timeout_s=1.0, max_packets=1)
        assert list(server.peers) == [talker.getsockname()]
    finally:
        server.close()
        for s in socks:
            s.close()
