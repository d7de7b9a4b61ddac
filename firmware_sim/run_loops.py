"""The loops that drive a :class:`~firmware_sim.app.Sitl` flight to its end, one per kind of plant.

Both hand every frame to the SITL's HIL link (-> ``Sitl._on_frame``) and end when it sets ``stop``:

* in-process plant (:mod:`firmware_sim.inproc_plant`): the plant is stepped right after the answer, over
  the same messages as an external plant; a burst of frames lost to a HIL loss fault lets the plant run on.
  The plant's sim time is the clock of its silence: after each burst, frames missing for SENS_TIMEOUT_S make
  the sensors stale (SENSOR_TIMEOUT, FS_SENS_ACTION) and for ``hil_timeout_s`` lose the plant. The firmware
  gets control only between bursts (MAX_LOST_BURST frames: 60 s at 0.1 s frames), so that is the resolution;
  frames that come back within one burst arrive late instead, and the HIL link marks the gap stale;
* external plant (``hil_url``): one datagram per receive; before the first frame the firmware sends
  heartbeats until the plant speaks or ``hil_timeout_s`` passes; once flying, a silent plant makes the
  sensors stale after SENS_TIMEOUT_S and is given up after ``hil_timeout_s`` (plant lost), on wall time.
  Datagrams that complete no frame go through a :class:`~mavlink_dialect.bytelink.FloodGuard`: in a flood,
  pending junk is dropped unparsed, so that it cannot queue the frames behind it (no frame is lost to it).

Both judge silence with :func:`_silence`. A plant that is lost (or whose simulation fails) ends the flight
with ``plant_lost`` and ``plant_lost_reason`` set and a last word to every ground station. These are the
Sitl's own loops, kept apart from its composition and per-frame glue: they read its state directly (no
accessors on the frame path).
"""

from __future__ import annotations

import logging

from firmware_sim.inproc_plant import PlantFailed
from firmware_sim.sitl_config import SitlError

log = logging.getLogger("firmware_sim.app")  # the SITL's logger: the user sees one source for a run's messages


def run_inproc(sitl) -> None:
    hil, link, plant = sitl.hil, sitl.link, sitl.plant
    hil.send_heartbeat(sitl.vehicle.armed, sitl.vehicle.phase)  # the firmware speaks first, as with an external plant
    plant.service()
    recv, handle, service = link.recv, hil.handle, plant.service
    try:
        _inproc_loop(sitl, recv, handle, service, plant)
    except PlantFailed as exc:  # the simulation itself broke: the flight ends as with a lost plant
        log.error("%s", exc)
        _tell_ground_plant_lost(sitl, 0.0, "the plant's simulation failed", reason=str(exc))


def _inproc_loop(sitl, recv, handle, service, plant) -> None:
    while not sitl.stop:
        msgs = recv()
        if not msgs:
            if plant.lost_burst():  # a HIL loss fault took a whole burst of frames: the plant ran on
                for g in sitl.ground:  # the ground stays served (a command may clear the fault) ...
                    g.service(sitl.clock.now_us)
                service()  # ... and the plant reads what the firmware relayed to it
                # silent in the plant's sim time (up to the time limit) since the last frame the firmware had
                now_us = min(plant.time_us, sitl.max_sim_us)
                if _silence(sitl, (now_us - max(sitl.hil.last_raw_time_us, 0)) * 1e-6,
                            sitl.params.get("SENS_TIMEOUT_S"), "in-process plant (HIL loss)"):
                    return
                plant.retry_lost()
                if plant.time_us >= sitl.max_sim_us:
                    log.warning("every HIL frame lost up to the simulated time limit")
                    sitl.stop = True
                continue
            raise SitlError("in-process plant stopped answering")
        handle(msgs)  # -> _on_frame: control, ground links, actuator answer
        service()  # the plant steps on the answer and sends the next frame


def run_external(sitl) -> None:
    from mavlink_dialect.transport import LinkError

    try:
        _external_loop(sitl)
    except LinkError as exc:  # the link itself failed (e.g. the serial line hung up)
        log.error("plant link %s: %s", sitl.cfg.hil_url, exc)
        _tell_ground_plant_lost(sitl, 0.0, f"link failed ({exc})")


def _external_loop(sitl) -> None:
    hil, link, wall, cfg = sitl.hil, sitl.link, sitl.wall, sitl.cfg
    if cfg.lockstep:  # the plant's next frame comes within µs of the answer
        from mavlink_dialect.transport import watch_for_lockstep

        watch_for_lockstep(link)
    from mavlink_dialect.bytelink import FloodGuard

    recv, handle, monotonic_s = link.recv, hil.handle, wall.monotonic_s
    unanswered = FloodGuard(link, f"plant link {cfg.hil_url}", log).unanswered
    last_rx = last_idle = monotonic_s()
    last_hb = -1e9
    while not sitl.stop:
        # One datagram per call: a frame is one datagram, read by the same system call that waited for it.
        msgs = recv(0.02, 1)
        now = monotonic_s()
        if msgs and handle(msgs):
            last_rx = now
            continue
        if unanswered(now) and now - last_idle < 0.02:
            continue  # a datagram that completed no frame: the checks below still run every 20 ms
        last_idle = now
        if hil.stats["frames"] == 0:
            if now - last_hb >= 0.5:
                hil.send_heartbeat(sitl.vehicle.armed, sitl.vehicle.phase)
                last_hb = now
            if now - last_rx > cfg.hil_timeout_s:
                raise SitlError(f"no plant frames on {cfg.hil_url} within {cfg.hil_timeout_s:g} s")
            for g in sitl.ground:
                g.service(sitl.clock.now_us)
            continue
        for g in sitl.ground:
            g.service(sitl.clock.now_us)
        if now - last_rx > 0.5 and now - last_hb >= 0.5:
            hil.send_heartbeat(sitl.vehicle.armed, sitl.vehicle.phase)  # a restarted plant learns its peer again (its first frame carries RESET)
            last_hb = now
        if _silence(sitl, now - last_rx, sitl.params.get("SENS_TIMEOUT_S") / max(cfg.speedup, 1.0),
                    f"plant on {cfg.hil_url}"):
            return


def _silence(sitl, silent_s: float, stale_after_s: float, plant: str) -> bool:
    """The plant has sent no frame for ``silent_s``: past ``stale_after_s`` the sensors are stale
    (SENSOR_TIMEOUT, and the failsafe acts as configured); past ``hil_timeout_s`` the plant is lost (True:
    the flight ends). Events carry the firmware's time, the last frame's."""
    if silent_s > stale_after_s:
        sitl.vehicle.set_sensor_timeout(True)
        sitl.failsafe.update(sitl.clock.now_us * 1e-6, sitl._gcs_silence_s)
    timeout_s = sitl.cfg.hil_timeout_s
    if silent_s > timeout_s:
        log.error("%s silent for %.0f s: stopping", plant, timeout_s)
        _tell_ground_plant_lost(sitl, silent_s)
        return True
    return False


def _tell_ground_plant_lost(sitl, silent_s: float, why: str = "", reason: str = "") -> None:
    """The flight ends as plant lost (``reason``: for the run's result; default ``why``). Before the process
    stops: STATUSTEXT and a last HEARTBEAT/SYS_STATUS on every ground link."""
    v = sitl.vehicle
    why = why or f"no sensor frames for {silent_s:.0f} s"
    sitl.plant_lost = True
    sitl.plant_lost_reason = reason or why
    v._emit(0, f"plant lost: {why} at {v.sample.altitude_m:.0f} m; stopping")
    from mavlink_dialect import mavlink

    for g in sitl.ground:
        g.service(sitl.clock.now_us)
        g.streams.send_once(mavlink.MAVLINK_MSG_ID_HEARTBEAT)
        g.streams.send_once(mavlink.MAVLINK_MSG_ID_SYS_STATUS)
