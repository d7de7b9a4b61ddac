"""Shared test setup: each test session generates the dialect bindings into its own cache folder."""

import os
import tempfile

# Generated bindings go to a per-session folder so tests never depend on a user's cache.
os.environ.setdefault("AIRSHIP_DIALECT_CACHE", tempfile.mkdtemp(prefix="airship-dialect-"))
os.environ.setdefault("MAVLINK20", "1")
