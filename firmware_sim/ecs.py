"""Environment control system: ΔP by exhausting ballonet air (paper §4.2.1).

Per control period T (eq 38-45, with the corrections to 43-45 explained in docs/model.md):

    e(k)  = ΔP(k) - r_ΔP(k)                                     (38)
    u'(k) = k_p e(k) + k_d (e(k) - e(k-1)) / T                   (39, 40)
    T_f   = k_d / k_p / N                                        (41)
    u(k)  = T_f/(T_f+T) u(k-1) + T/(T_f+T) u'(k)                 (43, corrected: backward Euler of 42)
    ṁ_air = -max(u, 0) if e > 0 else 0                           (44, corrected sign)
    f_air = |ṁ_air| / (C_air S_air √(2 P_in ΔP / (R_air T_air))), clipped to [0, 1]   (45, corrected)

u is the commanded exhaust flow in kg/s (positive = out). Valve saturation:
the fully open valve passes at most ṁ_max = C_air S_air √(2 P_in ΔP/(R_air T_air))
(eq 33, S_air = π d²/4); anti-windup clamps the filter state u to [0, ṁ_max]
so that it never integrates demand the valve cannot deliver (nor negative
flow, which an exhaust-only valve cannot make), and recovery after a
saturated stretch is immediate. ``saturated`` reports when the filtered demand u
asked for more than ṁ_max.

Gains, valve geometry, period and R_air are bound parameters (ECS_*, VALVE_*,
CTRL_RATE_HZ, R_AIR_JKGK); :meth:`params_changed` derives the filter and the
valve area from them. A step with a non-finite input is refused (counted in
``refused``): the filter keeps its last finite state and the valve its opening.
"""

from __future__ import annotations

import math


class PressureController:
    __slots__ = ("kp", "kd", "n", "period_s", "valve_diam_m", "valve_area_m2", "valve_cd", "r_air",
                 "u", "e_prev", "has_prev", "valve", "mdot", "saturated", "mdot_max", "c1", "c2", "refused")

    def __init__(self, kp: float = 0.0, kd: float = 0.0, n: float = 10.0, period_s: float = 0.1,
                 valve_diam_m: float = 0.0, valve_cd: float = 0.0, r_air: float = 287.0):
        self.kp, self.kd, self.n, self.period_s = kp, kd, n, period_s
        self.valve_diam_m, self.valve_cd, self.r_air = valve_diam_m, valve_cd, r_air
        self.params_changed()
        self.reset()
        self.refused = 0

    def params_changed(self) -> None:
        kp, kd, n, period_s, valve_diam_m = self.kp, self.kd, self.n, self.period_s, self.valve_diam_m
        self.valve_area_m2 = math.pi * valve_diam_m * valve_diam_m / 4.0  # eq 33 corrected
        tf = kd / kp / n if kp > 0.0 else 0.0  # eq 41
        self.c1 = tf / (tf + period_s)  # eq 43 corrected
        self.c2 = period_s / (tf + period_s)

    def reset(self) -> None:
        self.u = 0.0
        self.e_prev = 0.0
        self.has_prev = False
        self.valve = 0.0
        self.mdot = 0.0
        self.mdot_max = 0.0
        self.saturated = False

    def step(self, dp_pa: float, dp_ref_pa: float, p_in_pa: float, t_air_k: float) -> float:
        """One control period; returns the valve opening f_air in [0, 1]."""
        chk = dp_pa + dp_ref_pa + p_in_pa + t_air_k
        if chk - chk != 0.0:  # NaN or ±inf somewhere: refuse, keep the last finite state
            self.refused += 1
            return self.valve
        e = dp_pa - dp_ref_pa
        de = (e - self.e_prev) if self.has_prev else 0.0  # no derivative kick on the first sample
        self.e_prev, self.has_prev = e, True
        u = self.c1 * self.u + self.c2 * (self.kp * e + self.kd * de / self.period_s)  # u' of eq 40 into eq 43
        if dp_pa > 0.0 and p_in_pa > 0.0 and t_air_k > 0.0:
            mdot_max = self.valve_cd * self.valve_area_m2 * math.sqrt(2.0 * p_in_pa * dp_pa / (self.r_air * t_air_k))
        else:
            mdot_max = 0.0  # no outward flow without overpressure (eq 33 corrected)
        self.mdot_max = mdot_max
        if u > mdot_max:  # anti-windup: the state never exceeds what the valve can pass
            self.saturated = e > 0.0
            u = mdot_max
        else:
            self.saturated = False
            if u < 0.0:
                u = 0.0
        self.u = u
        if e > 0.0 and mdot_max > 0.0:  # eq 44-45
            self.mdot = -u
            f = u / mdot_max
            self.valve = f = 1.0 if f > 1.0 else f
            return f
        self.mdot = 0.0
        self.valve = 0.0
        return 0.0
