"""The runner submits flights in a bounded window and cancels what is left in one request.

A tiny in-process LocalCluster (one worker thread) and one-second flights; the client's submit and cancel
are wrapped to count what the runner asks of the scheduler."""

import pytest

from campaign.runner import IN_FLIGHT_PER_THREAD, MIN_IN_FLIGHT, run_campaign
from campaign.spec import campaign_from_dict
from campaign.store import read_flights

pytestmark = pytest.mark.timeout(300)

FLIGHTS = 12


def _spec():
    return campaign_from_dict({"name": "window", "samples": FLIGHTS, "sampler": "random", "seed": 3,
                               "max_sim_s": 1.0, "track_period_s": 0.0,
                               "inputs": [{"key": "film.solar_absorptivity", "dist": "uniform", "low": 0.1,
                                           "high": 0.16}]}, "window.toml")


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address="127.0.0.1:0") as cluster:
        with Client(cluster) as c:
            yield c


class Spy:
    """Wraps client.submit and client.cancel: flights in flight at each submit, every cancel request."""

    def __init__(self, client, monkeypatch):
        self.recorded = 0
        self.in_flight: list[int] = []
        self.submitted = 0
        self.cancels: list[list] = []
        submit, cancel = client.submit, client.cancel

        def spy_submit(*a, **kw):
            self.submitted += 1
            self.in_flight.append(self.submitted - self.recorded)
            return submit(*a, **kw)

        def spy_cancel(futures, *a, **kw):
            self.cancels.append(list(futures))
            return cancel(futures, *a, **kw)

        monkeypatch.setattr(client, "submit", spy_submit)
        monkeypatch.setattr(client, "cancel", spy_cancel)

    def on_row(self, row):
        self.recorded += 1


def test_at_most_the_window_is_in_flight(client, tmp_path, monkeypatch):
    spy = Spy(client, monkeypatch)
    stats = run_campaign(_spec(), tmp_path, client=client, progress=False, on_row=spy.on_row, max_in_flight=3)
    assert stats.flown == FLIGHTS and stats.lost == 0 and spy.submitted == FLIGHTS
    assert max(spy.in_flight) == 3  # the window is used, never exceeded
    assert spy.cancels == []  # nothing left over after a complete run
    df = read_flights(tmp_path)
    assert list(df["sample_index"]) == list(range(FLIGHTS)) and (df["status"] == "ok").all()


def test_the_default_window_follows_the_cluster(client, tmp_path, monkeypatch):
    spy = Spy(client, monkeypatch)
    spec = campaign_from_dict({"name": "window-default", "samples": MIN_IN_FLIGHT + 4, "sampler": "random",
                               "max_sim_s": 1.0, "track_period_s": 0.0}, "w.toml")
    run_campaign(spec, tmp_path, client=client, progress=False, on_row=spy.on_row)
    assert max(spy.in_flight) <= max(MIN_IN_FLIGHT, IN_FLIGHT_PER_THREAD * 1) < spec.flights


def test_an_interrupt_cancels_what_is_left_in_one_request_and_a_rerun_resumes(client, tmp_path, monkeypatch):
    spy = Spy(client, monkeypatch)
    from distributed import Future

    one_by_one = []
    real_cancel = Future.cancel
    monkeypatch.setattr(Future, "cancel", lambda self, *a, **kw: one_by_one.append(self) or real_cancel(self, *a, **kw))

    def interrupt_at_the_third(row):
        spy.on_row(row)
        if spy.recorded == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_campaign(_spec(), tmp_path, client=client, progress=False, on_row=interrupt_at_the_third,
                     max_in_flight=4)
    assert one_by_one == [] and len(spy.cancels) == 1 and 1 <= len(spy.cancels[0]) <= 4
    assert spy.submitted < FLIGHTS  # the rest was never submitted
    kept = set(read_flights(tmp_path)["sample_index"])
    assert len(kept) == 3  # the rows recorded before the interrupt were written
    stats = run_campaign(_spec(), tmp_path, client=client, progress=False, max_in_flight=4)
    assert stats.already_done == 3 and stats.flown == FLIGHTS - 3
    assert list(read_flights(tmp_path)["sample_index"]) == list(range(FLIGHTS))
