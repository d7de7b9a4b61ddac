"""Sending on a ground link: what one ``service`` call sends leaves in one write, and in lockstep stream
messages are held across calls.

One write per call: one datagram on UDP (split at the transport's size limit), so a ground station wakes up
once per tick instead of once per message. An impaired link keeps one datagram per message, so that its
loss, duplication and reordering act on messages.

Holding: when calls come faster than ``HOLD_WALL_S`` of the injected clock apart (lockstep far faster than
real time), a call that produced only stream messages holds them, and the next calls add theirs, until the
oldest is ``HOLD_SIM_US`` of sim time or ``HOLD_WALL_S`` old, ``HOLD_MAX_MSGS`` are held, or a reply or event
(anything not a stream) is sent. The byte stream, its order and its sequence numbers stay the same; only
fewer datagrams carry it (a ground station's wake-up per datagram costs more than the bytes). In real time
every call sends at once. ``GroundLink.close`` sends what is held.

``BatchedSends`` is a mixin of ``GroundLink`` (the send path runs every tick, so no extra call is added);
it uses the link's ``link``, ``stats``, ``now_s``, ``time_us`` and ``_closed``.
"""

from __future__ import annotations

import logging

from mavlink_dialect.transport import LinkError

log = logging.getLogger(__name__)

HOLD_WALL_S = 0.005
# A held datagram spans at most this much sim time, so that a lost one costs little: at 30 % loss a GCS's
# 5 s telemetry gap (DEGRADED) needs about 18 losses in a row (with 0.5 s it needed 9: once a flight or so).
HOLD_SIM_US = 200_000
HOLD_MAX_MSGS = 64


class BatchedSends:
    def _init_sends(self, now_s: float) -> None:
        self._batch: list | None = None  # messages of the current service() call, sent at its end
        self._urgent = False  # the current call sent something that is not a stream: write at its end
        self._held: list = []  # stream messages held across calls
        self._held_since: tuple[float, int] | None = None  # (clock s, sim µs) of the oldest held message
        self._last_call_s: float | None = None
        self.now_s = now_s  # the clock at the start of the current service() call

    def _flush(self, batch: list) -> None:
        """Write the held messages and ``batch``, or hold a stream-only batch (see the module docstring)."""
        held = self._held
        now = self.now_s
        if batch:  # the pace of the calls that send: does the next one come within HOLD_WALL_S?
            last, self._last_call_s = self._last_call_s, now
        else:
            last = now
        if not self._urgent and last is not None and now - last < HOLD_WALL_S:
            since = self._held_since
            if since is None:
                since = self._held_since = (now, self.time_us)
            if (now - since[0] < HOLD_WALL_S and self.time_us - since[1] < HOLD_SIM_US
                    and len(held) + len(batch) <= HOLD_MAX_MSGS):
                held += batch
                return
        if held:
            batch = held + batch
            self._held = []
        self._held_since = None
        self._write(batch)

    def send(self, msg) -> None:
        if self._closed:
            return
        self.stats["tx_msgs"] += 1
        if self._batch is not None:
            self._batch.append(msg)
            self._urgent = True  # a reply or an event: no holding
        else:
            if self._held:  # after what is held, in order
                held, self._held, self._held_since = self._held, [], None
                self._write(held)
            self._write([msg])

    def send_all(self, msgs: list) -> None:
        """Stream messages, in order (within ``service`` they may be held, see the module docstring)."""
        if self._closed or not msgs:
            return
        self.stats["tx_msgs"] += len(msgs)
        if self._batch is not None:
            self._batch += msgs
            return
        if self._held:
            msgs = self._held + msgs
            self._held, self._held_since = [], None
        if getattr(self.link, "impairment", None) is None:
            self._write(msgs)
        else:
            for m in msgs:  # impaired: one datagram per message (see service)
                self._write([m])

    def _write(self, msgs: list) -> None:
        if self._closed:
            return
        try:
            if len(msgs) == 1:
                self.link.send(msgs[0])
            else:
                self.link.send_many(msgs)
        except OSError as exc:  # e.g. network unreachable: a ground link must never stop the firmware
            self.stats["tx_errors"] += 1
            log.debug("send failed: %s", exc)
        except LinkError as exc:
            self.stats["tx_errors"] += 1
            self._link_lost(exc)
