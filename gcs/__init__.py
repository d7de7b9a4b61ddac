"""airship-gcs: the engineer's side of the MAVLink link.

Console, scripts, ascent profiles, Rerun telemetry, tlogs, paper-figure reports
and ``airship-gcs fly`` (SITL child process + scripted full ascent). Imports only
``mavlink_dialect`` from the project; never ``plant`` nor ``firmware_sim``.
"""
