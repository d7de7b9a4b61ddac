"""Flight control system: climb rate by vertical thrust, pole placement (paper §4.2.2).

    e_v = v - r_v                                  (46)
    ė_v = (B - D + T)/M - ṙ_v                      (47, 48)
    ė_v = -K1 e_v  (K1 > 0)                        (49, 50)
    T   = sat(M (-K1 e_v + ṙ_v) - (B - D), T_min, T_max)   (51, corrected, see docs/model.md:
          applied for every e_v, saturated to the actuator range instead of switched off)

M and B - D come from :mod:`firmware_sim.estimator` (sensor data only).
``demand_n`` keeps the unsaturated value so that the alarms can see how far
outside the range the law wanted to go. K1 and the range are bound parameters
(FCS_K1, THR_MIN_N, THR_MAX_N). A step whose demand is not finite (a non-finite
input) is refused and counted in ``refused``: thrust and demand keep their last
finite values.
"""

from __future__ import annotations


class ClimbController:
    __slots__ = ("k1", "t_min_n", "t_max_n", "thrust_n", "demand_n", "refused")

    def __init__(self, k1: float = 0.1, t_min_n: float = 0.0, t_max_n: float = 1.0):
        self.k1, self.t_min_n, self.t_max_n = k1, t_min_n, t_max_n
        self.thrust_n = t_min_n
        self.demand_n = 0.0
        self.refused = 0

    def idle(self) -> float:
        """Thrust off (phases without climb control): the minimum of the range (never above its maximum)."""
        t = self.t_min_n if self.t_min_n <= self.t_max_n else self.t_max_n
        self.thrust_n = self.demand_n = t
        return t

    def step(self, v_mps: float, r_v_mps: float, rdot_v_mps2: float, mass_kg: float, bd_n: float) -> float:
        e_v = v_mps - r_v_mps  # eq 46
        t = mass_kg * (-self.k1 * e_v + rdot_v_mps2) - bd_n  # eq 51
        if t - t != 0.0:  # NaN or ±inf: refuse, keep the last finite thrust
            self.refused += 1
            return self.thrust_n
        self.demand_n = t
        if t < self.t_min_n:
            t = self.t_min_n
        if t > self.t_max_n:  # also when a bad THR_MIN_N > THR_MAX_N: the maximum wins
            t = self.t_max_n
        self.thrust_n = t
        return t
