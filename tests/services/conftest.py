"""Fixtures of the ground-link tests; the kit itself is svc_kit.py."""

import pytest

from svc_kit import make_harness


@pytest.fixture
def harness(tmp_path):
    h = make_harness(param_file=tmp_path / "airship-sitl.parm")
    try:
        h.connect()
        yield h
    finally:
        h.link.close()
        h.gcs.close()
