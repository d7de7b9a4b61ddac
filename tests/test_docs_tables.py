"""The README's tables of failsafe/plausibility parameters and docs/contracts.md's stream table say what the code
does: every such parameter and every default stream is listed, with the code's units, range, default and rate."""

import re
from pathlib import Path

from firmware_sim.params import PARAM_DEFS
from firmware_sim.services.streams import DEFAULT_INTERVALS_US
from mavlink_dialect import mavlink

ROOT = Path(__file__).resolve().parents[1]
_TABLED = ("SENS_", "FS_", "PLS_")  # the README's parameter table: sensors, plausibility checks, failsafes


def _rows(text: str) -> dict[str, list[str]]:
    rows = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")] if line.startswith("|") else []
        if len(cells) >= 2:
            rows[cells[0].strip("`")] = cells[1:]
    return rows


def test_every_failsafe_and_plausibility_parameter_is_in_the_readme_table_as_defined():
    rows = _rows((ROOT / "README.md").read_text())
    for d in PARAM_DEFS:
        if not d.name.startswith(_TABLED):
            continue
        assert d.name in rows, f"{d.name} missing from the README parameter table"
        units, rng, default, meaning = rows[d.name][:4]
        assert (units, rng, default, meaning) == (d.units or "-", f"{d.min:g}..{d.max:g}", f"{d.default:g}",
                                                  d.description), d.name


def test_every_default_stream_is_in_the_contract_table_at_its_rate():
    rows = _rows((ROOT / "docs" / "contracts.md").read_text())
    for msg_id, interval_us in DEFAULT_INTERVALS_US.items():
        name = mavlink.mavlink_map[msg_id].msgname
        assert name in rows, f"{name} missing from the stream table of docs/contracts.md"
        rate = "off" if interval_us < 0 else f"{1e6 / interval_us:g} Hz"
        assert rows[name][0] == rate, (name, rows[name][0], rate)
        assert re.search(r"\w", rows[name][1]), name
