"""Fixtures of the ground-link tests; the kit itself is svc_kit.py."""

import pytest

from svc_kit import connected, make_harness


@pytest.fixture
def harness(tmp_path):
    with connected(make_harness(param_file=tmp_path / "airship-sitl.parm")) as h:
        yield h
