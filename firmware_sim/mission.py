"""Ascent profile and the reference trajectories of paper section 4.1.

Climb-rate reference (eq 35-37, generalised to any list of segments): within
a transition r_v moves from v_prev to v_new as

    r_v(τ) = v_prev + (v_new - v_prev) (1 - e^{-a τ})²,   τ = t - t_switch

Eq 35 is the case v_prev = 0, v_new = v_r, a = 0.01 (ASC_A_START); eq 36 is
v_r -> 2 v_r with a = 0.005 (ASC_A_CHANGE); eq 37 is 2 v_r -> 0 with a = 0.01
(ASC_A_DECEL), because 1 + e^{-2x} - 2e^{-x} = (1 - e^{-x})². A segment switch
happens when the measured altitude passes the segment top (t_s1 of §4.1.3);
v_prev is the reference at that instant, so r_v stays continuous.
The deceleration (t_s2) starts at top - h_d where h_d = 1.5 v / a is the
integral of eq 37 from 0 to ∞ (∫ v[1 - (1-e^{-aτ})²] dτ = v (2/a - 1/(2a))), with v the
reference it starts from: the segment speed once reached, less while a short last
segment is still accelerating (so that it stops at its top instead of at the start).

Pressure-difference reference (eq 34, generalised): r_ΔP(t) = DP_REF_PA +
50 e^{-0.05 t} + 100 e^{-0.01 t}, t since takeoff (500 Pa at t = 0). A
commanded target (MAV_CMD_AIRSHIP_SET_DP_TARGET) moves r_ΔP from its current
value to the target along e^{-(t - t_cmd)/τ}; target 0 returns to eq 34 the same
way.

Segments and their validation rules are the dialect's (:mod:`mavlink_dialect.ascent`),
shared with the ground station and the mission protocol.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mavlink_dialect.ascent import Limits, ProfileError, Segment, check_segments

_exp = math.exp

#: One segment of the profile (the dialect's record).
AscentSegment = Segment


@dataclass(frozen=True)
class AscentProfile:
    segments: tuple[AscentSegment, ...]

    @classmethod
    def paper(cls) -> "AscentProfile":
        """Paper §4.1.2: 0.5 m/s to 7 km, then 1 m/s to 20 km (v_r = 0.5 m/s)."""
        return cls((AscentSegment(7000.0, 0.5), AscentSegment(20000.0, 1.0)))

    @property
    def ceiling_m(self) -> float:
        return self.segments[-1].top_altitude_m

    def validate(self, vmin: float, vmax: float, ceil_max: float) -> tuple[bool, str]:
        """The dialect's rules (mavlink_dialect.ascent) with the vehicle's limits."""
        try:
            check_segments(self.segments, Limits(vmin, vmax, ceil_max))
        except ProfileError as exc:
            return False, str(exc)
        return True, ""

    def with_ceiling(self, ceiling_m: float) -> "AscentProfile":
        """Cut (or stretch the last segment) so that the profile ends at ``ceiling_m``."""
        kept = [s for s in self.segments if s.top_altitude_m < ceiling_m]
        nxt = next((s for s in self.segments if s.top_altitude_m >= ceiling_m), self.segments[-1])
        kept.append(AscentSegment(float(ceiling_m), nxt.climb_mps))
        return AscentProfile(tuple(kept))

    def with_speed(self, index: int, climb_mps: float) -> "AscentProfile":
        segs = list(self.segments)
        segs[index] = AscentSegment(segs[index].top_altitude_m, float(climb_mps))
        return AscentProfile(tuple(segs))


class ClimbReference:
    """Stateful r_v(t) and ṙ_v(t) over an :class:`AscentProfile` (plain floats, per tick)."""

    def __init__(self, profile: AscentProfile, a_start: float = 0.01, a_change: float = 0.005, a_decel: float = 0.01):
        self.profile = profile
        self.a_start, self.a_change, self.a_decel = a_start, a_change, a_decel
        self.segment = 0
        self.decelerating = False
        self.t_switch_s = 0.0
        self.v_from = 0.0
        self.v_to = 0.0
        self.a = a_start
        self.settled = False  # the current transition is over: r = v_to, ṙ = 0 until the next
        self.r = 0.0
        self.rdot = 0.0
        self.h_d_m = 0.0  # h_d used by the deceleration that started
        self.reached: list[int] = []  # segment indices reached, in order (drained by the vehicle)

    def start(self, t_s: float, v_now_ref: float = 0.0) -> None:
        self.segment = 0
        self.decelerating = False
        self._transition(t_s, v_now_ref, self.profile.segments[0].climb_mps,
                         self.a_start if v_now_ref == 0.0 else self.a_change)

    def _transition(self, t_s: float, v_from: float, v_to: float, a: float) -> None:
        self.t_switch_s, self.v_from, self.v_to, self.a = t_s, v_from, v_to, a
        self.settled = False

    def decel_distance_m(self) -> float:
        """h_d = 1.5 r / a (integral of eq 37) from the current reference r."""
        return 1.5 * self.r / self.a_decel

    def set_speed(self, t_s: float, v_mps: float) -> None:
        self.profile = self.profile.with_speed(self.segment, v_mps)
        self._transition(t_s, self.r, v_mps, self.a_change)

    def set_profile(self, t_s: float, profile: AscentProfile, altitude_m: float) -> None:
        self.profile = profile
        idx = next((i for i, s in enumerate(profile.segments) if s.top_altitude_m > altitude_m),
                   len(profile.segments) - 1)
        self.segment = idx
        self.decelerating = False
        self._transition(t_s, self.r, profile.segments[idx].climb_mps, self.a_change)

    def update(self, t_s: float, altitude_m: float) -> float:
        if not self.decelerating:
            segs = self.profile.segments
            last = len(segs) - 1
            while self.segment < last and altitude_m >= segs[self.segment].top_altitude_m:
                self.reached.append(self.segment)
                self.segment += 1
                self._eval(t_s)
                self._transition(t_s, self.r, segs[self.segment].climb_mps, self.a_change)
            if self.segment == last:
                if not self.settled:
                    self._eval(t_s)  # the reference the deceleration would start from
                if altitude_m >= segs[last].top_altitude_m - 1.5 * self.r / self.a_decel:
                    self.decelerating = True
                    self.h_d_m = self.decel_distance_m()
                    self._transition(t_s, self.r, 0.0, self.a_decel)
        if not self.settled:
            self._eval(t_s)
        return self.r

    def _eval(self, t_s: float) -> None:
        tau = t_s - self.t_switch_s
        if tau < 0.0:
            tau = 0.0
        at = self.a * tau
        if at > 40.0:  # e^-40 < 1e-17: the transition is over (r, ṙ stay put until the next one)
            self.r, self.rdot = self.v_to, 0.0
            self.settled = True
            return
        x = _exp(-at)
        dv = self.v_to - self.v_from
        self.r = self.v_from + dv * (1.0 - x) * (1.0 - x)
        self.rdot = dv * 2.0 * (1.0 - x) * self.a * x


class DpReference:
    """r_ΔP(t): eq 34, or a first-order move to a commanded target."""

    def __init__(self, final_pa: float = 350.0):
        self.final_pa = final_pa  # bound to DP_REF_PA
        self.reset()

    def reset(self) -> None:
        """Back to eq 34 from its start (500 Pa with the paper's 350 Pa)."""
        self.target_pa = 0.0  # 0 = follow eq 34
        self.t_cmd_s = 0.0
        self.offset0_pa = 0.0  # r(t_cmd) minus the curve being approached, at t_cmd
        self.tau_s = 60.0
        self.r = self.final_pa + 150.0

    def eq34(self, t_s: float) -> float:
        t = t_s if t_s > 0.0 else 0.0
        if t > 4000.0:  # both transients below 1e-15 Pa
            return self.final_pa
        return self.final_pa + 50.0 * _exp(-0.05 * t) + 100.0 * _exp(-0.01 * t)

    def command(self, t_since_takeoff_s: float, target_pa: float, tau_s: float) -> None:
        current = self.r
        self.target_pa, self.t_cmd_s, self.tau_s = target_pa, t_since_takeoff_s, tau_s
        base = target_pa if target_pa > 0 else self.eq34(t_since_takeoff_s)
        self.offset0_pa = current - base

    def update(self, t_since_takeoff_s: float) -> float:
        base = self.target_pa if self.target_pa > 0 else self.eq34(t_since_takeoff_s)
        if self.offset0_pa != 0.0:
            k = (t_since_takeoff_s - self.t_cmd_s) / self.tau_s
            if k > 40.0:
                self.offset0_pa = 0.0  # transition over
                self.r = base
                return base
            self.r = base + self.offset0_pa * _exp(-k)
        else:
            self.r = base
        return self.r
