"""Serial transport (``serial:DEVICE[:BAUD]``, pyserial): bytes in, frames parsed as they complete.

A line that fails (the far end of a pty closed, a USB adapter pulled) raises :class:`LinkError`
("serial link lost: ...") from ``recv`` and ``send``.
"""

from __future__ import annotations

import select

from mavlink_dialect.bytelink import LinkError, _ByteLink

_SERIAL_READ = 280  # bytes per "packet" of a serial read budget: one MAVLink 2 frame at most
BAUD_RANGE = (50, 4_000_000)


class SerialLink(_ByteLink):
    """A serial line (hardware plant, hardware flight computer, or a pty in tests)."""

    def __init__(self, device: str, baud: int, source_system: int, source_component: int):
        super().__init__(source_system, source_component)
        import serial  # pyserial

        self.device = device
        try:
            self.port = serial.Serial(device, baudrate=baud, timeout=0, write_timeout=2)
        except (serial.SerialException, OSError, ValueError, OverflowError) as exc:
            raise LinkError(f"serial:{device}: {str(exc).splitlines()[0] if str(exc) else exc!r}") from None

    def fileno(self) -> int:
        return self.port.fileno()

    def _lost(self, exc: Exception) -> LinkError:
        text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        return LinkError(f"serial link lost: {self.device}: {text}")

    def _write(self, buf: bytes) -> None:
        try:
            self.port.write(buf)
        except OSError as exc:  # pyserial's SerialException is an OSError: the line hung up or timed out
            raise self._lost(exc) from None

    def recv(self, timeout_s: float = 0.0, max_packets: int | None = None) -> list:
        self._flush_tx()
        try:
            if timeout_s > 0:
                select.select([self.port.fileno()], [], [], timeout_s)
            n = self.port.in_waiting or 0
            if max_packets is not None:
                n = min(n, max_packets * _SERIAL_READ)
            data = self.port.read(n) if n else b""
        except (OSError, ValueError) as exc:  # EIO once the far end of a pty closes; ValueError: port closed
            raise self._lost(exc) from None
        if data:
            self.rx_reads += 1
        imp = self._imp_rx
        if imp is None:
            return self._parse(data) if data else []
        if data:
            imp.push(data, self._now())
        out: list = []
        for chunk in imp.due(self._now()):  # a serial line is a byte stream: frames may span chunks
            out.extend(self._parse(chunk))
        return out

    def close(self) -> None:
        self.port.close()
