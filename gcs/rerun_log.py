"""Live (and replayed) telemetry into Rerun, batched with ``send_columns`` (issue #5 §4).

Messages are buffered as rows and sent as columns every ``flush_period_s`` of
wall time (tens of millions of scalars/s, vs ~50k/s for one ``rr.log`` each), so
logging keeps up with a ~20k msg/s lockstep stream. Everything is on the
simulated-time timeline ``sim_time`` (ENVELOPE_STATUS.time_boot_ms etc.);
messages without a timestamp take the latest simulated time seen.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import rerun as rr

from gcs import hull as hullmod
from gcs.blueprint import (
    BAND_PATHS,
    ENVELOPE_PATHS,
    EVENTS_PATH,
    FILM_MAP_PATH,
    HULL_PATH,
    TIMELINE,
    default_blueprint,
)
from gcs.power import PropellerModel
from mavlink_dialect import mavlink

log = logging.getLogger(__name__)

APP_ID = "airship-gcs"
# Wire field order, so that a fast-decoded message's ``_values`` tuple is already a row.
_ES_FIELDS = tuple(mavlink.MAVLink_envelope_status_message.fieldnames)
_SKIP_GENERIC = {"ENVELOPE_STATUS", "FILM_TEMPERATURE_MAP", "STATUSTEXT", "BAD_DATA"}
_COLORS = {
    "/flight/climb_ref": (230, 60, 60), "/envelope/dp_ref": (230, 60, 60),
    "/envelope/p_atm": (60, 120, 230), "/thermal/t_he": (60, 170, 60), "/thermal/t_atm": (60, 120, 230),
    "/envelope/band/safe_min": (150, 150, 150), "/envelope/band/safe_max": (150, 150, 150),
    "/envelope/band/target_min": (240, 170, 40), "/envelope/band/target_max": (240, 170, 40),
}


class RerunError(ValueError):
    """Bad --rerun option; one line."""


def open_recording(
    mode: str, target: str | None = None, *, recording_id: str | None = None, also_save: Path | None = None
) -> rr.RecordingStream | None:
    """``spawn | connect URL | serve | save FILE.rrd | off`` -> a RecordingStream (None for off).

    ``also_save``: with spawn/connect/serve, also write this .rrd (``fly`` always leaves DIR/flight.rrd).
    """
    if mode == "off":
        return None
    rec = rr.RecordingStream(APP_ID, recording_id=recording_id)
    bp = default_blueprint()
    if also_save is not None and mode in ("spawn", "connect", "serve"):
        Path(also_save).parent.mkdir(parents=True, exist_ok=True)
        if mode == "spawn":
            rec.spawn(connect=False, default_blueprint=bp)
            live = rr.GrpcSink()
        elif mode == "connect":
            live = rr.GrpcSink(target) if target else rr.GrpcSink()
        else:
            live = rr.GrpcServerSink()
        rec.set_sinks(live, rr.FileSink(str(also_save)), default_blueprint=bp)
        return rec
    if mode == "save":
        if not target:
            raise RerunError("--rerun save needs a FILE.rrd")
        Path(target).parent.mkdir(parents=True, exist_ok=True)
        rec.save(target, default_blueprint=bp)
    elif mode == "spawn":
        rec.spawn(default_blueprint=bp)
    elif mode == "connect":
        rec.connect_grpc(target, default_blueprint=bp) if target else rec.connect_grpc(default_blueprint=bp)
    elif mode == "serve":
        url = rec.serve_grpc(default_blueprint=bp)
        log.warning("Rerun serving at %s", url)
    else:
        raise RerunError(f"unknown --rerun mode {mode!r}: spawn|connect URL|serve|save FILE.rrd|off")
    return rec


def parse_rerun_option(values: list[str] | None, default_save: Path | None) -> tuple[str, str | None]:
    """argparse gives ['save', 'x.rrd'] / ['spawn'] / None -> (mode, target)."""
    if not values:
        return ("save", str(default_save)) if default_save else ("off", None)
    mode, target = values[0], (values[1] if len(values) > 1 else None)
    if mode == "save" and not target:
        if default_save is None:
            raise RerunError("--rerun save needs a FILE.rrd")
        target = str(default_save)
    return mode, target


class TelemetryLogger:
    """Listener for VehicleClient: buffers messages, flushes columns to ``rec``."""

    def __init__(
        self,
        rec: rr.RecordingStream,
        *,
        hull_geometry: hullmod.HullGeometry = hullmod.HullGeometry(),
        propeller: PropellerModel = PropellerModel(),
        film_range_k: tuple[float, float] = (190.0, 330.0),
        flush_period_s: float = 0.5,
        max_rows: int = 20000,
    ):
        self.rec = rec
        self.hull_geometry = hull_geometry
        self.propeller = propeller
        self.film_range_k = film_range_k
        self.flush_period_s = flush_period_s
        self.max_rows = max_rows
        self.sim_time_s = 0.0
        self._es_rows: list[tuple] = []
        self._generic: dict[str, tuple[tuple[str, ...], list, bool]] = {}
        self._link_rows: list[tuple[float, float, float]] = []
        self._mesh: hullmod.HullMesh | None = None
        self._next_flush_s = 0.0
        self.messages = 0
        #: Optional () -> (quality, lost), sampled at each flush (set by the Session).
        self.link_source = None
        self._log_styles()

    def _log_styles(self) -> None:
        names = {p: p.rsplit("/", 1)[-1] for p in list(ENVELOPE_PATHS.values()) + list(BAND_PATHS)}
        for path, name in names.items():
            kw = {"names": name}
            if path in _COLORS:
                kw["colors"] = [_COLORS[path]]
            self.rec.log(path, rr.SeriesLines(**kw), static=True)

    # -------------------------------------------------------------- per message
    def on_message(self, m) -> None:
        self.messages += 1
        t = m.get_type()
        if t == "ENVELOPE_STATUS":
            self.sim_time_s = m.time_boot_ms * 1e-3
            vals = m.__dict__.get("_values")
            self._es_rows.append(vals if vals is not None else tuple(getattr(m, f) for f in _ES_FIELDS))
            if len(self._es_rows) >= self.max_rows:
                self.flush()
            return
        if t == "FILM_TEMPERATURE_MAP":
            self._log_film_map(m)
            return
        if t == "STATUSTEXT":
            self.rec.set_time(TIMELINE, duration=self.sim_time_s)
            self.rec.log(EVENTS_PATH, rr.TextLog(m.text, level=_severity_level(m.severity)))
            return
        if t in _SKIP_GENERIC:
            return
        entry = self._generic.get(t)
        if entry is None:
            fields = tuple(
                f for f, ft, alen in zip(m.fieldnames, m.fieldtypes, m.array_lengths)
                if alen == 0 and ft != "char"
            )
            entry = self._generic[t] = (fields, [], len(fields) == len(m.fieldnames))
        tb = m.__dict__.get("time_boot_ms")
        if tb is not None and tb * 1e-3 > self.sim_time_s:
            self.sim_time_s = tb * 1e-3
        vals = m.__dict__.get("_values") if entry[2] else None
        entry[1].append((self.sim_time_s,) + (vals if vals is not None else tuple(getattr(m, f) for f in entry[0])))

    def link_sample(self, quality: float, lost: int) -> None:
        self._link_rows.append((self.sim_time_s, quality, float(lost)))

    def tick(self, now_s: float) -> None:
        if now_s >= self._next_flush_s:
            self._next_flush_s = now_s + self.flush_period_s
            self.flush()

    # -------------------------------------------------------------- flushing
    def _send(self, path: str, t: np.ndarray, values: np.ndarray) -> None:
        self.rec.send_columns(
            path,
            indexes=[rr.TimeColumn(TIMELINE, duration=t)],
            columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=np.float64)),
        )

    def flush(self) -> None:
        if self.link_source is not None:
            self.link_sample(*self.link_source())
        if self._es_rows:
            a = np.asarray(self._es_rows, dtype=np.float64)
            self._es_rows = []
            col = {f: a[:, i] for i, f in enumerate(_ES_FIELDS)}
            self._flush_envelope(col, col["time_boot_ms"] * 1e-3)
        for mtype, (fields, rows, _) in self._generic.items():
            if not rows:
                continue
            a = np.asarray(rows, dtype=np.float64)
            rows.clear()
            for i, f in enumerate(fields):
                self._send(f"/mavlink/{mtype}/{f}", a[:, 0], a[:, i + 1])
        if self._link_rows:
            a = np.asarray(self._link_rows)
            self._link_rows = []
            self._send("/link/quality", a[:, 0], a[:, 1])
            self._send("/link/lost", a[:, 0], a[:, 2])

    def _flush_envelope(self, col: dict, t: np.ndarray) -> None:
        for f, path in ENVELOPE_PATHS.items():
            self._send(path, t, col[f])
        self._send("/flight/climb_error", t, col["climb_mps"] - col["climb_ref_mps"])
        self._send("/envelope/dp_error", t, col["dp_pa"] - col["dp_ref_pa"])
        power = self.propeller.power_w(col["thrust_n"], col["climb_mps"], col["p_atm_pa"], col["t_atm_k"])
        self._send("/actuators/power", t, power)
        self._send("/thermal/diff/air_minus_atm", t, col["t_air_k"] - col["t_atm_k"])
        self._send("/thermal/diff/he_minus_atm", t, col["t_he_k"] - col["t_atm_k"])
        self._send("/thermal/diff/air_minus_he", t, col["t_air_k"] - col["t_he_k"])
        # Constant lines need only the ends of each batch (saves ~1.4 M scalars per full flight).
        ends = t[[0, -1]]
        for path, value in BAND_PATHS.items():
            self._send(path, ends, np.full(2, value))

    def _log_film_map(self, m) -> None:
        rows, cols = int(m.rows), int(m.cols)
        if rows <= 0 or cols <= 0 or rows * cols > 96:
            return
        self.sim_time_s = max(self.sim_time_s, m.time_boot_ms * 1e-3)
        if self._mesh is None or (self._mesh.rows, self._mesh.cols) != (rows, cols):
            self._mesh = hullmod.build_mesh(self.hull_geometry, rows, cols)
            self.rec.log(
                HULL_PATH,
                rr.Mesh3D(
                    vertex_positions=self._mesh.positions,
                    triangle_indices=self._mesh.triangles,
                    vertex_normals=self._mesh.normals,
                ),
                static=True,
            )
        map_k = hullmod.map_to_kelvin(m.temperature_ck, rows, cols)
        self.rec.set_time(TIMELINE, duration=m.time_boot_ms * 1e-3)
        lo, hi = self.film_range_k
        self.rec.log(HULL_PATH, rr.Mesh3D.from_fields(vertex_colors=hullmod.vertex_colors(self._mesh, map_k, lo, hi)))
        self.rec.log(FILM_MAP_PATH, rr.Tensor(map_k.astype(np.float32), dim_names=("row", "col")))

    def close(self) -> None:
        self.flush()
        self.rec.flush()
        self.rec.disconnect()  # finishes the .rrd (footer) / ends the stream


def _severity_level(sev: int) -> str:
    return "ERROR" if sev <= 3 else "WARN" if sev == 4 else "INFO" if sev <= 6 else "DEBUG"
