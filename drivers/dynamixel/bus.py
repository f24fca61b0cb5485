"""One half-duplex Dynamixel bus on a serial port: transactions with timeouts and bounded retries.

A transaction writes one instruction packet and collects the status packets of the servos that
must answer it. Each attempt waits at most ``timeout_s`` (plus the wire time of the expected
replies at the configured baud rate); servos still missing are asked again, up to ``retries``
more times, and then the transaction fails with :class:`DynamixelTimeoutError` naming them. The
caller's loop is never blocked longer than ``(retries + 1) * timeout``.

The port is any pyserial URL: a device (``/dev/ttyUSB0``), ``spy://...`` to hex-dump traffic,
``loop://`` for loopback tests. I/O deadlines are real time (pyserial's monotonic timeouts),
because bytes travel in real time whatever clock the rest of the robot runs on.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass

import serial
from serial.serialutil import Timeout

from drivers.dynamixel.codec import Codec
from drivers.dynamixel.errors import DynamixelProtocolError, DynamixelStatusError, DynamixelTimeoutError
from drivers.dynamixel.protocol2 import Instruction, PacketError, Status
from drivers.serial_port import SerialOwner, SerialPort
from mini_hw.errors import DeviceTimeoutError, HalError

BITS_PER_BYTE = 10
"""8N1 framing: start bit + 8 data bits + stop bit."""


@dataclass
class BusStats:
    """Counters of what went over the bus since :meth:`DynamixelBus.open`."""

    transactions: int = 0
    tx_bytes: int = 0
    rx_bytes: int = 0
    retries: int = 0
    timeouts: int = 0
    status_errors: int = 0


class DynamixelBus(SerialOwner):
    """Packets over a pyserial port for one set of servos sharing a wire."""

    def __init__(
        self,
        device: str,
        url: str,
        baudrate: int,
        codec: Codec,
        *,
        timeout_s: float = 0.02,
        retries: int = 2,
        describe: Callable[[int], str] | None = None,
        on_alert: Callable[[int, int], None] | None = None,
    ) -> None:
        self.device = device
        self.url = url
        self.baudrate = baudrate
        self.codec = codec
        self.timeout_s = timeout_s
        self.retries = retries
        self.describe = describe or (lambda dxl_id: f"id {dxl_id}")
        self.on_alert = on_alert
        self.stats = BusStats()
        self._serial = SerialPort(device, url, baudrate, timeout_s=timeout_s, write_timeout_s=1.0)
        self._parser = codec.parser()
        self._lock = threading.RLock()

    # -- port ------------------------------------------------------------------------------------
    def open(self) -> None:
        """Open the port; :class:`DeviceInitError` if it cannot be opened."""
        with self._lock:
            if self._serial.is_open:
                return
            self._serial.open()
            self._parser = self.codec.parser()
            self.stats = BusStats()

    def _require_port(self) -> serial.SerialBase:
        return self._serial.require()

    def wire_time(self, n_bytes: int) -> float:
        """Seconds ``n_bytes`` take on the wire at the configured baud rate."""
        return n_bytes * BITS_PER_BYTE / self.baudrate

    # -- raw I/O ---------------------------------------------------------------------------------
    def send(self, packet: bytes) -> None:
        """Write one packet (no reply expected, e.g. a broadcast SYNC_WRITE)."""
        with self._lock:
            port = self._require_port()
            try:
                port.write(packet)
            except serial.SerialTimeoutException as exc:
                raise DeviceTimeoutError(self.device, f"writing to {self.url!r} timed out") from exc
            except (serial.SerialException, OSError) as exc:
                raise self._port_failed(exc) from exc
            self.stats.tx_bytes += len(packet)

    def _collect(self, want: set[int], data_size: int, timeout: float) -> dict[int, Status]:
        """Read status packets until every id in ``want`` answered or ``timeout`` expired."""
        port = self._require_port()
        parser = self._parser
        got: dict[int, Status] = {}
        deadline = Timeout(timeout)
        per_status = self.codec.status_size(data_size)
        first = True
        try:
            while want:
                need = max(1, len(want) * per_status - parser.pending)
                if not first:
                    left = deadline.time_left()
                    if left <= 0:
                        break
                    port.timeout = left
                chunk = port.read(need)
                if not first:
                    port.timeout = self.timeout_s
                first = False
                if chunk:
                    self.stats.rx_bytes += len(chunk)
                    for packet in parser.feed(chunk):
                        try:
                            status = self.codec.status(packet)
                        except PacketError:
                            continue  # an echo or a stray instruction packet on the wire
                        if status.id in want:
                            got[status.id] = status
                            want.discard(status.id)
                if deadline.expired():
                    break
        except serial.SerialException as exc:
            raise self._port_failed(exc) from exc
        except OSError as exc:
            raise self._port_failed(exc) from exc
        return got

    def transact(
        self,
        packet: bytes,
        ids: Sequence[int],
        data_size: int = 0,
        *,
        instruction: str = "",
        resend: Callable[[list[int]], bytes] | None = None,
    ) -> dict[int, Status]:
        """Send ``packet`` and return the status of every id in ``ids``.

        Retries (re-sending ``resend(missing)`` when given, else ``packet``) for servos that did
        not answer, answered with a CRC error, or answered with the wrong data length. Raises
        :class:`DynamixelStatusError` for an error status, :class:`DynamixelTimeoutError` for
        servos that stayed silent, :class:`DeviceDisconnectedError` if the port fails.
        """
        codec = self.codec
        results: dict[int, Status] = {}
        pending = list(ids)
        problems: dict[int, str] = {}
        timeout = self.timeout_s + self.wire_time(len(packet) + len(ids) * codec.status_size(data_size))
        with self._lock:
            self.stats.transactions += 1
            for attempt in range(self.retries + 1):
                if attempt:
                    self.stats.retries += 1
                out = packet if attempt == 0 or resend is None else resend(pending)
                port = self._require_port()
                try:
                    if port.in_waiting:
                        port.reset_input_buffer()
                except (serial.SerialException, OSError) as exc:
                    raise self._port_failed(exc) from exc
                self._parser.reset()
                self.send(out)
                got = self._collect(set(pending), data_size, timeout)
                for dxl_id, status in got.items():
                    error = codec.command_error(status.error)
                    if codec.hardware_alert(status.error) and self.on_alert is not None:
                        self.on_alert(dxl_id, status.error)
                    if error:
                        if codec.retryable(status.error) and attempt < self.retries:
                            problems[dxl_id] = error
                            continue
                        self.stats.status_errors += 1
                        raise DynamixelStatusError(
                            self.device,
                            f"{self.describe(dxl_id)} answered {instruction or 'the instruction'} with an error: "
                            f"{error} (error byte 0x{status.error:02X})",
                            dxl_id,
                            status.error,
                        )
                    if data_size and len(status.data) != data_size:
                        problems[dxl_id] = f"returned {len(status.data)} bytes instead of {data_size}"
                        continue
                    results[dxl_id] = status
                    problems.pop(dxl_id, None)
                pending = [i for i in pending if i not in results]
                if not pending:
                    return results
            self.stats.timeouts += 1
            names = ", ".join(self.describe(i) + (f" ({problems[i]})" if i in problems else "") for i in pending)
            wrong_length = [i for i in pending if "bytes instead" in problems.get(i, "")]
            attempts = self.retries + 1
            if wrong_length and len(wrong_length) == len(pending):
                raise DynamixelProtocolError(self.device, f"bad {instruction or 'reply'} from {names}")
            raise DynamixelTimeoutError(
                self.device,
                f"no valid answer to {instruction or 'the instruction'} from {names} "
                f"after {attempts} attempt{'s' if attempts > 1 else ''} of {timeout * 1000:.0f} ms",
                tuple(pending),
            )

    # -- instructions ----------------------------------------------------------------------------
    def ping(self, dxl_id: int) -> Status:
        """PING one servo; in Protocol 2.0 the status data is model number (2 bytes) + firmware."""
        packet = self.codec.encode_instruction(dxl_id, Instruction.PING)
        return self.transact(packet, [dxl_id], self.codec.ping_data_size, instruction="PING")[dxl_id]

    def model_number(self, dxl_id: int) -> int:
        """The servo's model number (from PING in 2.0, from address 0 in 1.0)."""
        model = self.codec.model_from_ping(self.ping(dxl_id).data)
        if model is not None:
            return model
        data = self.read(dxl_id, 0, 2)
        return data[0] | (data[1] << 8)

    def scan(self, ids: Iterable[int] | None = None) -> dict[int, int]:
        """Which servos answer: id -> model number. Protocol 2.0 uses one broadcast PING."""
        candidates = list(range(self.codec.max_id + 1)) if ids is None else list(ids)
        found: dict[int, int] = {}
        if self.codec.broadcast_ping:
            size = self.codec.ping_data_size
            with self._lock:
                self._require_port().reset_input_buffer()
                self._parser.reset()
                self.send(self.codec.encode_instruction(self.codec.broadcast_id, Instruction.PING))
                wire = self.wire_time(len(candidates) * self.codec.status_size(size))
                got = self._collect(set(candidates), size, self.timeout_s * 3 + wire)
            for dxl_id, status in got.items():
                model = self.codec.model_from_ping(status.data)
                if model is not None:
                    found[dxl_id] = model
            return dict(sorted(found.items()))
        saved = self.retries
        self.retries = 0
        try:
            for dxl_id in candidates:
                try:
                    found[dxl_id] = self.model_number(dxl_id)
                except (DynamixelTimeoutError, DynamixelStatusError, DynamixelProtocolError):
                    continue
        finally:
            self.retries = saved
        return found

    def read(self, dxl_id: int, address: int, size: int) -> bytes:
        packet = self.codec.encode_instruction(dxl_id, Instruction.READ, self.codec.read_params(address, size))
        return self.transact(packet, [dxl_id], size, instruction=f"READ of address {address}")[dxl_id].data

    def write(self, dxl_id: int, address: int, data: bytes) -> None:
        """WRITE with a status reply (so an error or a missing servo is noticed)."""
        packet = self.codec.encode_instruction(dxl_id, Instruction.WRITE, self.codec.write_params(address, data))
        self.transact(packet, [dxl_id], 0, instruction=f"WRITE of address {address}")

    def reboot(self, dxl_id: int) -> None:
        """REBOOT (Protocol 2.0): clears a hardware error; torque comes back off."""
        self.transact(self.codec.encode_instruction(dxl_id, Instruction.REBOOT), [dxl_id], 0, instruction="REBOOT")

    def sync_write(self, address: int, size: int, items: Mapping[int, bytes]) -> None:
        """One broadcast SYNC_WRITE of ``size`` bytes at ``address`` for every servo in ``items``."""
        params = self.codec.sync_write_params(address, size, items)
        self.send(self.codec.encode_instruction(self.codec.broadcast_id, Instruction.SYNC_WRITE, params))

    def sync_read(self, address: int, size: int, ids: Sequence[int]) -> dict[int, bytes]:
        """``size`` bytes at ``address`` from every servo: one SYNC_READ in 2.0, READs in 1.0."""
        codec = self.codec
        if not codec.supports_sync_read:
            return {dxl_id: self.read(dxl_id, address, size) for dxl_id in ids}

        def packet(targets: Iterable[int]) -> bytes:
            return codec.encode_instruction(
                codec.broadcast_id, Instruction.SYNC_READ, codec.sync_read_params(address, size, targets)
            )

        statuses = self.transact(packet(ids), ids, size, instruction=f"SYNC_READ of address {address}", resend=packet)
        return {dxl_id: statuses[dxl_id].data for dxl_id in ids}


__all__ = ["BusStats", "DynamixelBus", "HalError"]
