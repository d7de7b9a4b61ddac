"""Fixtures for the HIL tests."""

import subprocess
import sys

import pytest

from _hilutil import env


@pytest.fixture
def plant_proc(tmp_path):
    """Factory: start ``python -m plant hil URL ...``; every process is killed at the end."""
    procs = []

    def start(url, *extra):
        cmd = [sys.executable, "-m", "plant", "hil", url, "--idle-timeout-s", "2", *extra]
        p = subprocess.Popen(cmd, cwd=tmp_path, env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        procs.append(p)
        return p

    yield start
    for p in procs:
        if p.poll() is None:
            p.kill()
        p.wait(timeout=10)
