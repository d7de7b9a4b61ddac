"""The paper's equations as printed can be flown: exhausting cools the air, so the ECS holds dP (no runaway)."""

from firmware_sim.flight import run_flight
from plant import PAPER_SCENARIO_PATH
from plant.scenario import SCENARIO_DIR

AS_PRINTED = SCENARIO_DIR / "paper_as_printed.toml"
FS_DP_REPORT_ONLY = {"FS_DP_ACTION": 0}  # the supercooling gas dips dP below its band near the ground


def test_as_printed_paper_flight_supercools_and_holds_dp_once_climbing():
    s = run_flight(AS_PRINTED, FS_DP_REPORT_ONLY, max_sim_s=1500.0, until_done=False, track_period_s=10.0)
    tr = s.track
    assert not s.aborted and tr.altitude_m[-1] > 400.0
    assert min(tr.dp_pa) < 0.0  # the ground dip the README describes
    late = [i for i, t in enumerate(tr.time_s) if t >= 1100.0]
    assert all(340.0 <= tr.dp_pa[i] <= 420.0 for i in late)
    assert all(max(tr.t_air_k[i], tr.t_he_k[i]) < tr.t_atm_k[i] - 10.0 for i in late)  # both gases supercool
    corrected = run_flight(PAPER_SCENARIO_PATH, FS_DP_REPORT_ONLY, max_sim_s=1500.0, until_done=False,
                           track_period_s=10.0).track
    assert all(corrected.t_he_k[i] > corrected.t_atm_k[i] for i in late)  # the corrected model superheats
