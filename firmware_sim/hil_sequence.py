"""frame_seq rules of the HIL link for every frame that is not simply the next one (see :mod:`firmware_sim.hil_link`).

``SequenceRules`` is a mixin of :class:`~firmware_sim.hil_link.HilLink`: the nominal frame never gets here
(``HilLink._frame`` checks for it inline), so the mixin adds no call on the frame path. It reads and writes
the link's sequence state (``last_raw_seq``, ``_got_raw_seq``, ``_next_raw_seq``, ``last_raw_time_us``,
``period_us``, ``stats``) and the record of the frame before the last (``_prev_*``, ``_suspect``).

Two rules keep one bad frame from costing more than itself:

* an outlier: a frame accepted with a jump (lost frames, or a time step unlike the frame period) is
  ``_suspect``; when the next frame continues the frame *before* it (number and time), the jump was the
  outlier's own, and the numbering goes on from the frame before (its "lost" frames are taken back);
* a RESET frame amid a flight (frame 0, as a restarted plant sends it) is answered with a safe command
  (valve closed, thrust 0, disarmed), but the flight restarts only when frame 1 follows it: a late or
  replayed frame 0 of this flight is followed by the flight's own next frame instead, and is dropped.
  A RESET flag on any other frame is not a restart (a restarted plant numbers from 0) and is ignored.
"""

from __future__ import annotations

import logging

from firmware_sim.records import SensorChannel
from mavlink_dialect import mavlink
from mavlink_dialect.fastcodec import factory

log = logging.getLogger("firmware_sim.hil_link")  # one logger for the HIL link's messages

SEQ_MASK, SEQ_HALF = 0xFFFFFFFF, 1 << 31  # frame_seq is a uint32
DEFAULT_PERIOD_US = 100_000  # frame period assumed until the same step has been seen twice
_FRAME_SEQ = SensorChannel.FRAME_SEQ.value
_RESET = mavlink.ENVELOPE_SENSOR_FLAGS_RESET
_LOCKSTEP = mavlink.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP
_MAKE_ACT = factory(mavlink.MAVLink_hil_actuator_controls_message)
_SAFE_CONTROLS = [0.0] * 16


class SequenceRules:
    def _init_sequence(self) -> None:
        # The frame before the last used one (outliers), and whether the last was accepted with a jump.
        self._prev_seq = self._prev_raw_seq = self._prev_time_us = self._prev_raw_time_us = -1
        self._suspect = False
        self._held_seq = -1  # seq of a frame whose time gap was not yet believed (see _hold_gap)
        self._last_lost = 0  # frames the last frame was counted as having lost
        self._last_dt_us = -1  # the last single-step time step (the period is learned from two alike)
        self._pending_reset: tuple[int, int] | None = None  # (frame_seq, time_usec) of an undecided RESET frame
        self._reset_answer = None
        self._spurious_reset_said = False

    def _sequence(self, m, raw: int, t_raw: int, last: int):
        """(seq to use, steps since the last, rejected bits), or None when the frame is not to be used."""
        st = self.stats
        if self._pending_reset is not None:
            if (raw, t_raw) == self._pending_reset:  # the undecided RESET frame again (its answer was lost)
                st["duplicates"] += 1
                self.link.send(self._reset_answer)
                return None
            restarted = self._resolve_reset(raw, t_raw)
            if restarted is not None:
                return restarted
        if last >= 0 and raw == self._got_raw_seq and t_raw == self.last_raw_time_us:
            st["duplicates"] += 1
            log.debug("duplicate frame %d: answer re-sent", raw)
            if self.last_answer is not None:
                self.link.send(self.last_answer)
            return None
        if last < 0:
            self._follow(raw)
            return raw, 1, 0  # the first frame: the plant's numbering
        if m.flags & _RESET:
            if raw == 0:
                self._pending_reset = (raw, t_raw)
                self._next_raw_seq = -1  # every frame comes here until the next one decides
                self._reset_answer = _MAKE_ACT(t_raw, _SAFE_CONTROLS, 0, _LOCKSTEP)
                self.link.send(self._reset_answer)
                log.info("RESET frame 0 (time_usec %d): a restarted plant's, or a late copy; the next frame decides",
                         t_raw)
                return None
            if not self._spurious_reset_said:
                self._spurious_reset_said = True
                log.warning("RESET flag on frame %d ignored: a restarted plant numbers its frames from 0", raw)
        ahead = (raw - self.last_raw_seq) & SEQ_MASK  # 1 = the next frame, modulo the uint32 wrap
        if ahead == 1:
            self._follow(raw)
            return last + 1, 1, 0  # the wrap from 2^32 - 1 to 0
        if ahead >= SEQ_HALF or ahead == 0:  # behind the next frame
            n = (raw - self._prev_raw_seq) & SEQ_MASK  # frames since the one before the last
            if (self._suspect and self._prev_seq >= 0 and 0 < n < (self._got_raw_seq - self._prev_raw_seq) & SEQ_MASK
                    and self._prev_raw_time_us < t_raw < self.last_raw_time_us
                    and self._last_lost * self.period_us >= self.sensor_timeout_us):
                # The last frame jumped (number and time) by a gap, and this one, between the frame before it and
                # the jump, continues that frame: the jump was the last frame's own (a corrupt copy of a frame in
                # between); a frame a few behind is a late one instead (stale, below). Its lost frames were none;
                # the numbering goes on from here.
                st["seq_errors"] += 1
                st["lost"] += n - 1 - self._last_lost
                log.warning("frame_seq %d continues frame %d: the frame in between (%d) was an outlier", raw,
                            self._prev_raw_seq, self._got_raw_seq)
                self._follow(raw)
                return self._prev_seq + n, n, _FRAME_SEQ
            if t_raw <= self.last_raw_time_us:
                st["stale"] += 1
                log.debug("stale frame %d after %d dropped", raw, self._got_raw_seq)
                return None
            return self._broken(raw, last)
        # Ahead of the next frame: lost frames, unless the time says this is the very next one.
        dt = t_raw - self.last_raw_time_us
        if self.last_raw_time_us >= 0 and 0 < dt < self.period_us + self.period_us // 2:
            return self._broken(raw, last)
        st["lost"] += ahead - 1
        log.warning("lost %d plant frame(s) before frame %d", ahead - 1, raw)
        self._follow(raw)
        return last + ahead, ahead, 0

    def _resolve_reset(self, raw: int, t_raw: int):
        """The frame after an undecided RESET frame: frame 1 after it restarts the flight (returns the rule's
        result for this frame); anything else makes the RESET frame a late copy, dropped (returns None, and
        this frame is judged by the flight's own numbering)."""
        r_seq, r_t = self._pending_reset
        self._pending_reset = None
        self._next_raw_seq = (self.last_raw_seq + 1) & SEQ_MASK
        if raw == (r_seq + 1) & SEQ_MASK and t_raw > r_t:
            self.stats["resets"] += 1
            log.warning("plant reset detected (frame %d after %d)", raw, self._got_raw_seq)
            self.last_time_us = self.last_raw_time_us = -1
            self.period_us, self._last_dt_us = DEFAULT_PERIOD_US, -1
            self._prev_seq = self._prev_raw_seq = self._prev_time_us = self._prev_raw_time_us = -1
            self._suspect = False
            self._held_seq = -1
            self._rej_since.clear()
            if self.on_reset is not None:
                self.on_reset()
            self._follow(raw)
            return raw, 1, 0
        self.stats["stale"] += 1
        log.warning("RESET frame 0 followed by frame %d, not frame 1: a late copy, dropped", raw)
        return None

    def _hold_gap(self, seq: int, t_raw: int, last_t: int) -> tuple[int, bool]:
        """A frame whose time is more than SENS_TIMEOUT_S after the last: a gap only when the next frame
        continues it (one corrupt stamp must not read as a sensor loss, whose failsafe may abort). Until then its
        time is rejected and the firmware's clock moves one frame period. Returns (time to use, suspect)."""
        self._held_seq = seq
        self._last_dt_us = -1  # no period is learnt from it
        self.stats["time_rejected"] += 1
        log.warning("frame %d: time_usec %d is %.1f s after the last frame: a gap if the next frame continues it",
                    seq, t_raw, (t_raw - self.last_raw_time_us) * 1e-6)
        return last_t + self.period_us, True

    def _follow(self, raw: int) -> None:
        self.last_raw_seq = self._got_raw_seq = raw
        self._next_raw_seq = (raw + 1) & SEQ_MASK

    def _broken(self, raw: int, last: int):
        """A frame after the last one whose frame_seq does not fit: used as the next frame (FRAME_SEQ
        rejected). Numbering goes on from the expected number, unless this frame continues the previous
        frame's own (broken) number: then the plant renumbered, and its numbering is followed."""
        got = self._got_raw_seq
        if got != self.last_raw_seq and raw == (got + 1) & SEQ_MASK:
            log.warning("plant renumbered its frames: frame_seq %d follows %d (expected %d)", raw, got,
                        self._next_raw_seq)
            self._follow(raw)
            return last + 1, 1, 0
        self.stats["seq_errors"] += 1
        log.warning("frame_seq %d where %d was due, with a later time_usec: taken as the next frame", raw,
                    self._next_raw_seq)
        expected = self._next_raw_seq
        self.last_raw_seq, self._got_raw_seq = expected, raw
        self._next_raw_seq = (expected + 1) & SEQ_MASK
        return last + 1, 1, _FRAME_SEQ
