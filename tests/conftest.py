"""Shared test setup: each test session generates the dialect bindings into its own cache folder."""

import atexit
import os
import shutil
import signal
import subprocess
import tempfile

import pytest

# Generated bindings go to a per-session folder so tests never depend on a user's cache;
# subprocesses inherit the variable and reuse the same folder.
if "AIRSHIP_DIALECT_CACHE" not in os.environ:
    _cache = tempfile.mkdtemp(prefix="airship-dialect-")
    os.environ["AIRSHIP_DIALECT_CACHE"] = _cache
    atexit.register(shutil.rmtree, _cache, ignore_errors=True)
os.environ.setdefault("MAVLINK20", "1")

# A suite started in the background by a shell without job control inherits SIGINT ignored, and every process a
# test starts would inherit that too: the Ctrl-C tests would see no Ctrl-C. A handler (unlike an ignore) is
# reset to the default in the children at exec, so they answer SIGINT as they do for a user.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)



@pytest.fixture
def interrupted():
    """``interrupted(args, ready, line, **popen)``: start ``args``, call ``ready(proc)`` (it returns once the
    process is where the Ctrl-C should land), send one SIGINT, and check Ctrl-C's answer: exactly ``line`` on
    stderr, exit 130 or -SIGINT (the interpreter's own exit after a Ctrl-C; a shell shows 130 for both).
    Returns stdout. The process never outlives the test."""

    def run(args, ready, line: str, **popen) -> str:
        p = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **popen)
        try:
            ready(p)
            p.send_signal(signal.SIGINT)
            out, err = p.communicate(timeout=120)  # only stops a hung test
        finally:
            if p.poll() is None:
                p.kill()
                p.communicate()
        assert p.returncode in (130, -signal.SIGINT) and err.strip().splitlines() == [line], (p.returncode, err)
        return out

    return run
