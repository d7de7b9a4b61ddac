"""Actuator power for the paper's figure 14 (the paper does not state its model).

Model (stated, documented in the report): ideal actuator-disk momentum theory for
vertical propellers in axial climb, divided by a figure of merit:

    v_i = -v/2 + sqrt((v/2)^2 + T / (2 rho A))      induced velocity, v = climb rate >= 0
    P   = T (v + v_i) / FM

rho = P_atm / (R_air T_atm); A = total disk area of ``n_rotors`` of ``diameter_m``.
Thrust T <= 0 gives P = 0. Descent (v < 0) is evaluated at v = 0 (hover induced
power), which avoids the vortex-ring region that momentum theory cannot describe.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

R_AIR = 287.05  # J/(kg K)


@dataclass(frozen=True)
class PropellerModel:
    diameter_m: float = 2.5
    n_rotors: int = 2
    figure_of_merit: float = 0.7

    @property
    def disk_area_m2(self) -> float:
        return self.n_rotors * math.pi * self.diameter_m**2 / 4

    def power_w(self, thrust_n, climb_mps, p_atm_pa, t_atm_k):
        """Vectorised: accepts floats or numpy arrays."""
        t = np.maximum(np.asarray(thrust_n, dtype=float), 0.0)
        v = np.maximum(np.asarray(climb_mps, dtype=float), 0.0)
        rho = np.asarray(p_atm_pa, dtype=float) / (R_AIR * np.asarray(t_atm_k, dtype=float))
        rho = np.maximum(rho, 1e-6)
        vi = -v / 2 + np.sqrt((v / 2) ** 2 + t / (2 * rho * self.disk_area_m2))
        return t * (v + vi) / self.figure_of_merit
