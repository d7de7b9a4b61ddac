"""Console and script numbers are checked before anything is sent: text, NaN and infinities are refused."""

from __future__ import annotations

import pytest

from gcs.commands import execute
from gcs.session import Session


class _NothingMaySend:
    """A client whose every use fails the test: a refused line must not reach the vehicle."""

    def __getattr__(self, name):
        def used(*args, **kwargs):
            raise AssertionError(f"client.{name}{args} called for a line that should have been refused")
        return used


@pytest.mark.parametrize("line", [
    "speed nan", "speed inf", "speed fast", "dp-target nan", "dp-target 400 -inf", "ascend inf",
    "sleep nan", "sleep inf", "wait altitude>=100 timeout=nan", "wait altitude>=100 sim_timeout=inf",
    "param set ASC_VMAX_MPS nan", "fault dp_pa bias nan",
])
def test_non_finite_or_bad_numbers_are_refused_with_one_line(line):
    out = execute(Session(_NothingMaySend(), out=lambda t: None), line)
    assert not out.ok and "\n" not in out.text and "number" in out.text, out
