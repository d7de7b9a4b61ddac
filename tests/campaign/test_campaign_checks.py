"""Campaign input refused in one line at load time: wrong types, firmware parameters the SITL refuses
together, too many flights, a damaged campaign.json, a scheduler nobody can join; date ranges drawn fast."""

import json
import logging
from datetime import datetime, timedelta, timezone

import pytest

from campaign import distributions
from campaign.cli import main as campaign_main
from campaign.spec import MAX_FLIGHTS, CampaignError, campaign_from_dict

ABS = {"key": "film.solar_absorptivity", "dist": "uniform", "low": 0.1, "high": 0.16}


def _refused(raw, *words):
    with pytest.raises(CampaignError) as e:
        campaign_from_dict(raw, "c.toml")
    msg = str(e.value)
    assert msg.startswith("c.toml: ") and "\n" not in msg, msg
    for w in words:
        assert w in msg, msg
    return msg


@pytest.mark.parametrize("raw", [None, [], [1, 2], "name = 'x'", 3])
def test_a_campaign_that_is_not_a_table_is_one_line(raw):
    _refused(raw, "a campaign is a table of keys")


@pytest.mark.parametrize("dist", [["uniform"], {}, {"uniform": 1}, 3, None])
def test_dist_of_a_wrong_type_is_one_line(dist):
    _refused({"name": "t", "inputs": [dict(ABS, dist=dist)]}, "inputs[0]: dist = ", "is not valid; allowed uniform")


@pytest.mark.parametrize("key", [["film.solar_absorptivity"], {"film": 1}, 3])
def test_input_key_of_a_wrong_type_is_one_line(key):
    _refused({"name": "t", "inputs": [dict(ABS, key=key)]}, "inputs[0].key: scenario key")


def test_an_override_key_that_is_not_a_string_is_one_line():
    _refused({"name": "t", "overrides": {1: 2}}, "overrides: scenario key 1 is not valid")


def test_a_fault_entry_with_a_list_target_is_one_line():
    _refused({"name": "t", "faults": [{"name": "f", "probability": 0.5,
                                       "entry": {"target": ["dp_pa"], "kind": "bias", "magnitude": 1.0}}]},
             "faults[0].entry refused by the scenario", "target = ['dp_pa'] is not valid")


def test_check_refuses_a_list_target_in_a_campaign_file(tmp_path, capsys):
    f = tmp_path / "c.toml"
    f.write_text('name = "t"\nsamples = 2\n[[faults]]\nname = "f"\nprobability = 0.5\n'
                 'entry = { target = ["dp_pa"], kind = "bias", magnitude = 1.0 }\n')
    assert campaign_main(["check", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "faults[0].entry refused by the scenario" in err[0]


def test_a_fault_params_table_of_the_wrong_type_names_the_fault():
    _refused({"name": "t", "faults": [{"name": "f", "probability": 0.5, "params": []}]},
             "faults[0].params = [] must be a table")


@pytest.mark.parametrize("value", ["300", True, [300]])
def test_a_fixed_param_that_is_not_a_number_is_refused(value):
    _refused({"name": "t", "params": {"ASC_CEIL_M": value}}, "params.ASC_CEIL_M = ", "must be a number")


def test_choice_weights_whose_sum_overflows_are_refused():
    _refused({"name": "t", "inputs": [{"key": "film.solar_absorptivity", "dist": "choice", "values": [0.1, 0.2],
                                       "weights": [1e308, 1e308]}]}, "sum to inf")
    spec = campaign_from_dict({"name": "t", "samples": 64, "sampler": "lhs", "inputs": [
        {"key": "film.solar_absorptivity", "dist": "choice", "values": [0.1, 0.2], "weights": [1e300, 1e300]}]})
    assert {d.inputs["film.solar_absorptivity"] for d in spec.draws()} == {0.1, 0.2}  # large but finite: fine


def test_every_value_a_choice_can_draw_is_checked():
    values = [100.0, 200.0, 300.0, "x", 500.0]  # the three quantiles probed for other kinds miss "x"
    _refused({"name": "t", "inputs": [{"param": "ASC_CEIL_M", "dist": "choice", "values": values}]},
             "the distribution reaches 'x'")
    ok = campaign_from_dict({"name": "t", "inputs": [{"param": "ASC_CEIL_M", "dist": "choice", "values": values,
                                                      "weights": [1, 1, 1, 0, 1]}]})  # never drawn
    assert "x" not in {d.inputs["ASC_CEIL_M"] for d in ok.draws()}


# -- firmware parameters judged together, as the SITL sets them (set_many: pairs LOW <= HIGH on the result)

def test_fixed_params_that_break_an_ordered_pair_are_refused(tmp_path, capsys):
    _refused({"name": "t", "params": {"THR_MIN_N": 500, "THR_MAX_N": 100}},
             "params: the firmware refuses them together", "THR_MIN_N: 500 N is above THR_MAX_N", "every flight")
    f = tmp_path / "c.toml"
    f.write_text('name = "t"\nsamples = 2\n[params]\nTHR_MIN_N = 500\nTHR_MAX_N = 100\n')
    assert campaign_main(["check", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "THR_MIN_N: 500 N is above THR_MAX_N" in err[0]


def test_fixed_params_are_judged_with_the_vehicle_constants():
    # the default vehicle's thrust is 0-1000 N: the firmware gets THR_MAX_N = 1000 from it
    _refused({"name": "t", "params": {"THR_MIN_N": 1500}}, "THR_MIN_N: 1500 N is above THR_MAX_N (1000 N)")
    # raising both together is one change, judged on the result (the order in the file does not matter)
    both = campaign_from_dict({"name": "t", "params": {"THR_MIN_N": 1500, "THR_MAX_N": 2000}})
    assert both.params == {"THR_MIN_N": 1500.0, "THR_MAX_N": 2000.0}


def test_a_pair_with_a_value_drawn_per_flight_is_judged_at_its_draws():
    # THR_MAX_N is drawn (600-700 N) in every flight: the fixed 100 N never flies
    assert campaign_from_dict({"name": "t", "params": {"THR_MIN_N": 500, "THR_MAX_N": 100}, "inputs": [
        {"param": "THR_MAX_N", "dist": "uniform", "low": 600, "high": 700}]}).flights == 16
    # THR_MIN_N drawn up to 200 N against a fixed THR_MAX_N of 100 N: its upper tail is refused
    _refused({"name": "t", "params": {"THR_MAX_N": 100}, "inputs": [
        {"param": "THR_MIN_N", "dist": "uniform", "low": 0, "high": 200}]},
        "inputs[0] (THR_MIN_N): the distribution reaches", "refuses with the fixed params")
    # a told-the-truth firmware (vehicle_config = drawn) with a drawn thrust range: left to the flights
    assert campaign_from_dict({"name": "t", "vehicle_config": "drawn", "params": {"THR_MIN_N": 700}, "inputs": [
        {"key": "thrust.max_n", "dist": "uniform", "low": 600, "high": 1200}]}).flights == 16


def test_fault_params_are_judged_with_the_fixed_params():
    _refused({"name": "t", "faults": [{"name": "weak", "probability": 0.1, "params": {"THR_MIN_N": 2000}}]},
             "faults[0] (weak).params: the firmware refuses them", "every flight that draws the fault")
    assert campaign_from_dict({"name": "t", "faults": [
        {"name": "weak", "probability": 0.1, "params": {"THR_MIN_N": 2000, "THR_MAX_N": 3000}}]}).flights == 16


# -- size

def test_flights_are_capped_and_a_large_campaign_is_announced(tmp_path, capsys):
    _refused({"name": "t", "sampler": "sobol", "samples": MAX_FLIGHTS // 2, "inputs": [ABS]},
             f"makes {MAX_FLIGHTS // 2 * 3} flights", f"allowed at most {MAX_FLIGHTS} flights")
    _refused({"name": "t", "samples": MAX_FLIGHTS + 1}, "samples = ", "out of range")
    f = tmp_path / "big.toml"
    f.write_text('name = "big"\nsamples = 20000\nsampler = "random"\nmax_sim_s = 1.0\n')
    assert campaign_main(["check", str(f)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("airship-campaign: warning: big: 20000 flights")
    assert "core-hours" in err[0]
    f.write_text('name = "small"\nsamples = 20\n')
    assert campaign_main(["check", str(f)]) == 0
    assert capsys.readouterr().err == ""


def test_draws_are_made_when_asked_for():
    spec = campaign_from_dict({"name": "t", "samples": 50, "sampler": "lhs", "inputs": [ABS]})
    it = spec.iter_draws(skip={0, 2})
    assert [next(it).index for _ in range(3)] == [1, 3, 4]
    assert [d for d in spec.iter_draws() if d.index not in {0, 2}] == list(spec.iter_draws(skip={0, 2}))


# -- date ranges

def test_a_date_range_builds_its_windows_once(monkeypatch):
    calls = []
    real = distributions._windows
    monkeypatch.setattr(distributions, "_windows", lambda *a: calls.append(1) or real(*a))
    tz = timezone(timedelta(hours=8))
    d = distributions.parse_distribution("x", {"dist": "date_range", "start": datetime(1990, 1, 1, tzinfo=tz),
                                               "end": datetime(2030, 1, 1, tzinfo=tz), "daily_window_h": [6, 10]})
    times = [d.ppf(u / 200) for u in range(200)]
    assert len(calls) == 1 and times == sorted(times) and all(6 <= t.hour <= 10 for t in times)
    import pickle

    assert len(pickle.dumps(d)) < 1000 and pickle.loads(pickle.dumps(d)).ppf(0.3) == d.ppf(0.3)  # cache not sent


def test_a_date_range_draws_the_same_instants_as_walking_the_days():
    """The search over cumulative window lengths lands where the walk over the windows does."""
    tz = timezone(timedelta(hours=8))
    for window in ([6.0, 10.0], [0.5, 23.75], None, [6.123456789, 10.5]):
        table = {"dist": "date_range", "start": datetime(2026, 1, 1, 3, 17, 5, tzinfo=tz),
                 "end": datetime(2026, 4, 1, tzinfo=timezone.utc)}
        if window is not None:
            table["daily_window_h"] = window
        d = distributions.parse_distribution("x", table)
        spans = distributions._windows(table["start"], table["end"], window)
        total = sum((b - a).total_seconds() for a, b in spans)
        for u in [0.0, 1e-9, 0.25, 0.5, 0.7310585786, 0.999999, 1.0 - 1e-12] + [k / 997 for k in range(997)]:
            target = min(max(u, 1e-12), 1 - 1e-12) * total
            for a, b in spans:
                if target < (b - a).total_seconds():
                    want = a + timedelta(seconds=round(target))
                    break
                target -= (b - a).total_seconds()
            else:
                want = spans[-1][1]
            assert d.ppf(u) == want, (window, u)


# -- a results folder's campaign.json

def _folder(tmp_path):
    from campaign.store import ResultStore

    spec = campaign_from_dict({"name": "t", "samples": 2, "sampler": "random", "max_sim_s": 900.0}, "t.toml")
    ResultStore(tmp_path, spec)
    return spec, tmp_path / "campaign.json"


@pytest.mark.parametrize("text, words", [
    ("[1, 2]", "not a campaign.json of airship-campaign (a JSON object), but a list"),
    ('"x"', "but str 'x'"),
    ("{bad", "unreadable"),
    ("\xff\xfe", "unreadable"),
])
def test_a_campaign_json_that_is_not_an_object_is_refused_by_run_and_report(tmp_path, capsys, text, words):
    spec, meta = _folder(tmp_path)
    meta.write_text(text, encoding="latin-1")
    f = tmp_path / "t.toml"
    f.write_text('name = "t"\nsamples = 2\nsampler = "random"\nmax_sim_s = 900.0\n')
    for argv in (["run", str(f), "--out", str(tmp_path), "--no-progress"], ["report", str(tmp_path)]):
        assert campaign_main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"{meta}: " in err[0] and words in err[0], err


@pytest.mark.parametrize("change, words", [
    (lambda m: m.pop("hash"), "no key 'hash'"),
    (lambda m: m.update(inputs=[{"x": 1}]), 'inputs = [{\'x\': 1}] must be a list of objects with "name"'),
    (lambda m: m.update(samples="4"), "samples = '4' must be an integer >= 1"),
    (lambda m: m.update(sampler="grid"), "sampler = 'grid' must be one of random|lhs|sobol"),
    (lambda m: m.update(faults=[3]), "faults = [3] must be a list of objects"),
    (lambda m: m.update(max_sim_s="long"), "max_sim_s = 'long' must be a number > 0"),
])
def test_a_damaged_campaign_json_is_one_line(tmp_path, capsys, change, words):
    _spec, meta = _folder(tmp_path)
    m = json.loads(meta.read_text())
    assert m["max_sim_s"] == 900.0  # the report censors a flight that never reached the ceiling at it
    change(m)
    meta.write_text(json.dumps(m))
    assert campaign_main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{meta}: damaged or not written by airship-campaign: " in err[0] and words in err[0], err


# -- the scheduler

@pytest.mark.parametrize("url", ["inproc://nope", "inproc://127.0.0.1/1/1"])
def test_an_inproc_scheduler_nobody_listens_at_is_one_line_before_anything_is_written(tmp_path, capsys, url):
    assert campaign_main(["run", "quick", "--out", str(tmp_path / "out"), "--scheduler", url, "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"--scheduler {url}: no scheduler listens" in err[0] and not (tmp_path / "out").exists()


def test_run_campaign_turns_a_failed_join_into_a_campaign_error(tmp_path):
    from campaign.runner import run_campaign

    spec = campaign_from_dict({"name": "t", "samples": 1, "max_sim_s": 1.0})
    with pytest.raises(CampaignError) as e:
        run_campaign(spec, tmp_path, scheduler="inproc://127.0.0.1/1/1", progress=False)
    assert str(e.value).startswith("--scheduler inproc://127.0.0.1/1/1: cannot join it (") and "\n" not in str(e.value)


@pytest.mark.parametrize("raw, words", [
    ({"plant_dt_s": 2.5}, ("plant_dt_s", "out of range")),
    ({"plant_dt_s": 0.1, "track_period_s": 0.01}, ("track_period_s", "shorter than the plant frame period")),
])
def test_frame_and_track_periods_the_sitl_refuses_are_refused_by_check(raw, words):
    _refused({"name": "t", **raw}, *words)


def test_a_flight_whose_plant_is_lost_is_an_error_row():
    from campaign.task import fly

    spec = campaign_from_dict({"name": "t", "samples": 1, "max_sim_s": 600.0, "track_period_s": 0.0,
                               "overrides": {"faults": [{"target": "hil", "kind": "loss", "magnitude": 1.0,
                                                         "at_s": 5.0}]}})
    before = logging.getLogger("firmware_sim").level
    row = fly(spec, spec.draws()[0]).row
    assert row["status"] == "error" and row["error"].startswith("plant lost: ") and row["success"] is False
    assert row["plant_lost"] is True and row["sim_s"] is not None  # what it flew up to the loss is kept
    assert logging.getLogger("firmware_sim").level == before  # the flight left the caller's logging alone


def test_workers_drop_only_the_heartbeat_error_of_a_closing_cluster():
    from campaign.worker_preload import _ShutdownNoise

    def record(msg):
        return logging.LogRecord("distributed.worker", logging.ERROR, __file__, 1, msg, (), None)

    noise = _ShutdownNoise()
    assert not noise.filter(record("Failed to communicate with scheduler during heartbeat."))
    assert noise.filter(record("Compute Failed"))  # anything else still reaches the terminal
