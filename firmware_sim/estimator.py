"""Mass and net-force estimator for the FCS, from sensor data only.

The firmware never reads plant truth. From each sensor frame:

* ballonet air mass, ideal gas: m_air = P_in V_ballonet / (R_air T_air), with
  P_in = ENVELOPE_SENSORS.p_in_pa, V_ballonet = ENVELOPE_SENSORS.ballonet_volume_m3,
  T_air = ENVELOPE_SENSORS.t_air_k;
* total mass (eq 1): M = m_air + M_HE_KG + M_S_KG (configuration parameters);
* net buoyancy minus drag from the vertical dynamics (eq 23, v̇ = (B - D + T)/M):
  B - D ≈ M a_meas - T_applied, where a_meas = -HIL_SENSOR.zacc - g0 (FRD specific
  force to upward acceleration) and T_applied is the thrust the plant applied over
  the step that ended at this frame (the previous command, after saturation).
  The raw value passes a first-order low-pass filter (time constant FCS_BD_TAU_S,
  backward Euler at the frame period) so that sensor noise does not reach the
  thrust; with ideal sensors τ may be 0 and the estimate is exact with one frame
  of delay. B - D changes slowly (exhausting ~0.05 kg/s changes B by ~0.5 N/s),
  so a lag τ leaves a climb error of about (dB/dt) τ / (M K1).

Masses, τ and R_air are bound parameters (M_HE_KG, M_S_KG, FCS_BD_TAU_S,
R_AIR_JKGK). An update with a non-finite input is refused (counted in
``refused``): the estimates keep their last finite values.
"""

from __future__ import annotations


class MassForceEstimator:
    __slots__ = ("m_he_kg", "m_s_kg", "tau_s", "r_air", "m_air_kg", "mass_kg", "bd_n", "initialised", "refused")

    def __init__(self, m_he_kg: float = 0.0, m_s_kg: float = 0.0, tau_s: float = 0.0, r_air: float = 287.0):
        self.m_he_kg, self.m_s_kg, self.tau_s, self.r_air = m_he_kg, m_s_kg, tau_s, r_air
        self.refused = 0
        self.reset()

    def reset(self) -> None:
        self.m_air_kg = 0.0
        self.mass_kg = self.m_he_kg + self.m_s_kg
        self.bd_n = 0.0
        self.initialised = False

    def update(self, dt_s: float, p_in_pa: float, v_ballonet_m3: float, t_air_k: float,
               accel_up_mps2: float, thrust_applied_n: float) -> None:
        chk = p_in_pa + v_ballonet_m3 + t_air_k + accel_up_mps2 + thrust_applied_n
        if chk - chk != 0.0:  # NaN or ±inf: refuse, keep the last finite estimates
            self.refused += 1
            return
        m_air = p_in_pa * v_ballonet_m3 / (self.r_air * t_air_k) if t_air_k > 0.0 else 0.0
        self.m_air_kg = m_air if m_air > 0.0 else 0.0
        m = self.m_air_kg + self.m_he_kg + self.m_s_kg  # eq 1
        self.mass_kg = m
        raw = m * accel_up_mps2 - thrust_applied_n  # eq 23 solved for B - D
        if not self.initialised or self.tau_s <= 0.0:
            self.bd_n = raw
            self.initialised = True
        else:
            alpha = dt_s / (self.tau_s + dt_s)
            self.bd_n += alpha * (raw - self.bd_n)
