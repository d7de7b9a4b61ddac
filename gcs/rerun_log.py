"""Live (and replayed) telemetry into Rerun, batched with ``send_columns``.

Messages are buffered as rows and sent as columns every ``flush_period_s`` of
wall time (tens of millions of scalars/s, vs ~50k/s for one ``rr.log`` each), so
logging keeps up with a ~20k msg/s lockstep stream. Everything is on the
simulated-time timeline ``sim_time`` (ENVELOPE_STATUS.time_boot_ms etc.);
messages without a timestamp take the latest simulated time seen.
"""

from __future__ import annotations

import logging
import math
import socket
from pathlib import Path
from urllib.parse import urlsplit

import numpy as np
import rerun as rr

from gcs import hull as hullmod
from gcs import rrd_file
from gcs.blueprint import (
    BAND_PATHS,
    ENVELOPE_PATHS,
    EVENTS_PATH,
    FILM_MAP_PATH,
    HULL_PATH,
    TIMELINE,
    default_blueprint,
)
from gcs.linkstats import TimeGapTracker
from gcs.power import PropellerModel
from gcs.rerun_flush import FLUSH_TIMEOUT_S, BoundedFlush
from gcs.statustext import StatusTextAssembler
from mavlink_dialect import mavlink

log = logging.getLogger(__name__)

APP_ID = "airship-gcs"
# Wire field order, so that a fast-decoded message's ``_values`` tuple is already a row.
_ES_FIELDS = tuple(mavlink.MAVLink_envelope_status_message.fieldnames)
_PHASE_IDX, _ALARMS_IDX = _ES_FIELDS.index("phase"), _ES_FIELDS.index("alarms")
#: Events, not streams: every one is logged.
_EVERY_GENERIC = {"COMMAND_ACK", "MISSION_ITEM_REACHED", "MISSION_ACK", "PARAM_VALUE"}
_SKIP_GENERIC = {"ENVELOPE_STATUS", "FILM_TEMPERATURE_MAP", "STATUSTEXT", "BAD_DATA"}
_COLORS = {
    "/flight/climb_ref": (230, 60, 60), "/envelope/dp_ref": (230, 60, 60),
    "/envelope/p_atm": (60, 120, 230), "/thermal/t_he": (60, 170, 60), "/thermal/t_atm": (60, 120, 230),
    "/envelope/band/safe_min": (150, 150, 150), "/envelope/band/safe_max": (150, 150, 150),
    "/envelope/band/target_min": (240, 170, 40), "/envelope/band/target_max": (240, 170, 40),
}


class RerunError(ValueError):
    """Bad --rerun option; one line."""


DEFAULT_GRPC_URL = "rerun+http://127.0.0.1:9876/proxy"
PROBE_TIMEOUT_S = 2.0


def probe_viewer(url: str | None, timeout_s: float = PROBE_TIMEOUT_S) -> None:
    """RerunError unless something accepts a TCP connection at ``url``: with nothing listening, rerun's
    gRPC sink buffers everything and its flush then waits for ever."""
    url = url or DEFAULT_GRPC_URL
    parts = urlsplit(url.removeprefix("rerun+"))
    try:
        host, port = parts.hostname, parts.port or 9876
    except ValueError as exc:
        raise RerunError(f"--rerun connect {url}: {exc}") from None
    if not host:
        raise RerunError(f"--rerun connect {url}: invalid endpoint, expected rerun+http://HOST:PORT/proxy")
    try:
        socket.create_connection((host, port), timeout=timeout_s).close()
    except OSError as exc:
        raise RerunError(f"--rerun connect {url}: no Rerun viewer at {host}:{port} "
                         f"({exc.strerror or exc}); start one with `rerun` or use --rerun save FILE.rrd") from None


def open_recording(
    mode: str, target: str | None = None, *, recording_id: str | None = None, also_save: Path | None = None
) -> rr.RecordingStream | None:
    """``spawn | connect URL | serve | save FILE.rrd | off`` -> a RecordingStream (None for off).

    ``also_save``: with spawn/connect/serve, also write this .rrd (``fly`` always leaves DIR/flight.rrd).
    """
    if mode == "off":
        return None
    if mode == "connect":
        probe_viewer(target)
    try:
        return _open(mode, target, recording_id, also_save)
    except (RuntimeError, ValueError, OSError) as exc:  # rerun's own errors (bad endpoint, unwritable file)
        text = (str(exc).splitlines() or [exc.__class__.__name__])[0]
        raise RerunError(f"--rerun {mode}{' ' + target if target else ''}: {text}") from None


def _open(mode: str, target: str | None, recording_id: str | None, also_save: Path | None) -> rr.RecordingStream:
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
    """Listener for VehicleClient: buffers messages, flushes them to ``rec`` as columns.

    Sizes (full 7.6 h flight at 10 Hz: about 25 MB in a few hundred chunks): ENVELOPE_STATUS
    goes to Rerun at up to ``envelope_rate_hz`` of simulated time (the tlog keeps every
    sample; a row where the phase or alarms change is always kept), the standard streams
    (GLOBAL_POSITION_INT ..., which repeat it) at ``generic_rate_hz``, film maps at their
    own rate. A message costs
    a tuple append here; colours and columns are computed per batch at ``flush``. The
    ``.rrd`` is written as it goes (flushed every ``flush_period_s`` of wall time, so a
    killed GCS leaves a readable file); ``close`` finishes it and compacts it
    (:mod:`gcs.rrd_file`). A live viewer that dies or hangs costs one bounded wait and one warning
    (:mod:`gcs.rerun_flush`), not the flight.
    """

    def __init__(
        self,
        rec: rr.RecordingStream,
        *,
        hull_geometry: hullmod.HullGeometry = hullmod.HullGeometry(),
        propeller: PropellerModel = PropellerModel(),
        film_range_k: tuple[float, float] = (190.0, 330.0),
        flush_period_s: float = 1.0,
        max_rows: int = 20000,
        envelope_rate_hz: float = 1.0,
        generic_rate_hz: float = 0.2,
        save_path: Path | None = None,
        flush_timeout_s: float = FLUSH_TIMEOUT_S,
    ):
        self.rec = rec
        self.hull_geometry = hull_geometry
        self.propeller = propeller
        self.film_range_k = film_range_k
        self.flush_period_s = flush_period_s
        self.max_rows = max_rows
        self.save_path = save_path
        self._es_step_s = 1.0 / envelope_rate_hz if envelope_rate_hz > 0 else 0.0
        self._generic_step_s = 1.0 / generic_rate_hz if generic_rate_hz > 0 else 0.0
        self._generic_next_s: dict[str, float] = {}
        self._next_es_s = -math.inf
        self._last_state: tuple = ()
        self.sim_time_s = 0.0
        self._es_rows: list[tuple] = []
        self._generic: dict[str, tuple[tuple[str, ...], list, bool]] = {}
        self._link_rows: list[tuple[float, float, float]] = []
        self._gaps = TimeGapTracker()
        self._link_prev = (0, 0)
        self._film = FilmMapBatcher(rec, hull_geometry, film_range_k)
        self._texts = StatusTextAssembler()
        self._next_flush_s = 0.0
        self._sink = BoundedFlush(rec, timeout_s=flush_timeout_s)  # a dead viewer must not stall the flight
        self.messages = 0
        #: Optional () -> (received, lost) cumulative frame counts, sampled at each flush (set by the Session).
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
            self._on_envelope(m)
            return
        if t == "FILM_TEMPERATURE_MAP":
            self.sim_time_s = max(self.sim_time_s, m.time_boot_ms * 1e-3)
            self._film.add(m)
            return
        if t == "STATUSTEXT":
            for st in self._texts.feed(m):
                self.rec.set_time(TIMELINE, duration=self.sim_time_s)
                self.rec.log(EVENTS_PATH, rr.TextLog(st.text, level=_severity_level(st.severity)))
            return
        if t in _SKIP_GENERIC:
            return
        tb = m.__dict__.get("time_boot_ms")
        if tb is not None and tb * 1e-3 > self.sim_time_s:
            self.sim_time_s = tb * 1e-3
        if self.sim_time_s < self._generic_next_s.get(t, -math.inf) and t not in _EVERY_GENERIC:
            return
        self._generic_next_s[t] = self.sim_time_s + self._generic_step_s
        entry = self._generic.get(t)
        if entry is None:
            lengths = dict(zip(m.ordered_fieldnames, m.array_lengths))  # array_lengths is in wire order
            fields = tuple(f for f, ft in zip(m.fieldnames, m.fieldtypes) if lengths[f] == 0 and ft != "char")
            entry = self._generic[t] = (fields, [], len(fields) == len(m.fieldnames))
        vals = m.__dict__.get("_values") if entry[2] else None
        entry[1].append((self.sim_time_s,) + (vals if vals is not None else tuple(getattr(m, f) for f in entry[0])))

    def _on_envelope(self, m) -> None:
        t_ms = m.time_boot_ms
        t = t_ms * 1e-3
        gap = self._gaps.update(t_ms)
        if gap is not None:  # nothing arrived in between: the link quality is 0 across the gap
            eps = min(1e-3, 0.25 * gap.duration_s)
            self._link_rows += [(gap.start_s + eps, 0.0, math.nan), (gap.end_s - eps, 0.0, math.nan)]
        if t < self.sim_time_s - 1.0:
            self._next_es_s = -math.inf  # the vehicle restarted
        self.sim_time_s = t
        vals = m.__dict__.get("_values")
        row = vals if vals is not None else tuple(getattr(m, f) for f in _ES_FIELDS)
        state = (row[_PHASE_IDX], row[_ALARMS_IDX])
        if t < self._next_es_s and state == self._last_state:
            return
        self._next_es_s = t + self._es_step_s
        self._last_state = state
        self._es_rows.append(row)
        if len(self._es_rows) >= self.max_rows:
            self.flush()

    def link_sample(self, received: int, lost: int) -> None:
        """Link quality since the previous sample (not since the start, so that it falls during loss)."""
        d_rx, d_lost = received - self._link_prev[0], lost - self._link_prev[1]
        self._link_prev = (received, lost)
        quality = d_rx / (d_rx + d_lost) if d_rx + d_lost > 0 else math.nan
        self._link_rows.append((self.sim_time_s, quality, float(lost + self._gaps.missing)))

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
        if self._sink.stalled:  # a hung viewer: what is sent piles up in rerun until logging blocks
            self._es_rows, self._link_rows = [], []
            for _, rows, _ in self._generic.values():
                rows.clear()
            self._film.drop()
            return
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
        self._film.flush()
        if self._link_rows:
            a = np.asarray(sorted(self._link_rows))
            self._link_rows = []
            q = np.isfinite(a[:, 1])
            if q.any():
                self._send("/link/quality", a[q, 0], a[q, 1])
            n = np.isfinite(a[:, 2])
            if n.any():
                self._send("/link/lost", a[n, 0], a[n, 2])
        self._sink.flush(self.sim_time_s)  # to the file now: a killed GCS leaves everything up to here readable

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

    def close(self) -> None:
        self.flush()
        self._sink.close()  # finishes the .rrd (footer) / ends the stream
        if self.save_path is not None and Path(self.save_path).exists():
            rrd_file.optimize(Path(self.save_path))


def _packed_lut() -> np.ndarray:
    rgba = hullmod.colormap(np.linspace(0.0, 1.0, 256)).astype(np.uint32)
    return (rgba[:, 0] << 24) | (rgba[:, 1] << 16) | (rgba[:, 2] << 8) | rgba[:, 3]  # Rgba32: 0xRRGGBBAA


_LUT = _packed_lut()  # 256 colours of the film-temperature map


class FilmMapBatcher:
    """FILM_TEMPERATURE_MAP -> the hull's vertex colours and the map (a depth image in K), one column batch
    per flush. The hull mesh itself is static; only its vertex colours change over time."""

    def __init__(self, rec: rr.RecordingStream, geometry: hullmod.HullGeometry, range_k: tuple[float, float]):
        self.rec, self.geometry, self.range_k = rec, geometry, range_k
        self.mesh: hullmod.HullMesh | None = None
        self._t: list[float] = []
        self._maps: list[np.ndarray] = []

    def add(self, m) -> None:
        rows, cols = int(m.rows), int(m.cols)
        if rows <= 0 or cols <= 0 or rows * cols > 96:
            return
        if self.mesh is not None and (self.mesh.rows, self.mesh.cols) != (rows, cols):
            self.flush()  # the grid changed: send what has the old shape first
            self.mesh = None
        if self.mesh is None:
            self._start(rows, cols)
        self._t.append(m.time_boot_ms * 1e-3)
        self._maps.append(m.temperature_ck[: rows * cols])

    def _start(self, rows: int, cols: int) -> None:
        self.mesh = hullmod.build_mesh(self.geometry, rows, cols)
        self.rec.log(HULL_PATH, rr.Mesh3D(vertex_positions=self.mesh.positions, triangle_indices=self.mesh.triangles,
                                          vertex_normals=self.mesh.normals), static=True)
        lo, hi = self.range_k  # the map as a depth image: kelvin per cell, coloured like the hull
        fmt = rr.components.ImageFormat(width=cols, height=rows, channel_datatype="F32")
        self.rec.log(FILM_MAP_PATH, rr.DepthImage.from_fields(format=fmt, colormap="inferno", depth_range=(lo, hi),
                                                              meter=1.0), static=True)

    def drop(self) -> None:
        self._t, self._maps = [], []

    def flush(self) -> None:
        if not self._t or self.mesh is None:
            return
        mesh = self.mesh
        t = np.asarray(self._t)
        n = len(t)
        maps_k = np.asarray(self._maps, dtype=np.float32).reshape(n, mesh.rows * mesh.cols) / 100.0
        self._t, self._maps = [], []
        lo, hi = self.range_k
        level = np.clip((maps_k - lo) * (255.0 / max(hi - lo, 1e-9)), 0, 255).astype(np.uint8)  # NaN -> 0
        colors = _LUT[level][:, mesh.cell_of_vertex].reshape(-1)  # per cell, then per vertex
        index = [rr.TimeColumn(TIMELINE, duration=t)]
        self.rec.send_columns(HULL_PATH, indexes=index, columns=rr.Mesh3D.columns(
            vertex_colors=colors).partition([len(mesh.cell_of_vertex)] * n))
        self.rec.send_columns(FILM_MAP_PATH, indexes=index,
                              columns=rr.DepthImage.columns(buffer=np.ascontiguousarray(maps_k).view(np.uint8)))


def _severity_level(sev: int) -> str:
    return "ERROR" if sev <= 3 else "WARN" if sev == 4 else "INFO" if sev <= 6 else "DEBUG"
