"""A fake OnRobot Compute Box behind pymodbus 3.16's client API (``ModbusTcpClient``).

It keeps the RG2's documented registers (device id 65): 0 force (0.1 N), 1 width
(0.1 mm), 2 control (16 = grip with offset), 267 actual width, 268 status bits (0 busy,
1 grip detected, 3/5 safety switches, 6 safety error). A grip command makes the busy bit
rise and the fingers travel at ``speed`` until the target or an object (``object_width``)
stops them; the grip-detected bit is then set if an object stopped them. Faults can be
switched on: unreachable box, I/O errors, error responses, a stuck busy bit, a safety
error, a request that hangs (``hang_seconds``). Requests to another device id get an error
response, as from a real Modbus server.

Every request is counted as it arrives, whatever its fate (``requests``, ``write_count``,
``read_count``); ``writes`` holds only the writes the box accepted.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field


class ModbusIOError(Exception):
    """What pymodbus raises when a request gets no answer (ModbusIOException)."""


@dataclass
class Response:
    registers: list[int] = field(default_factory=list)
    error: bool = False

    def isError(self) -> bool:
        return self.error


@dataclass
class FakeComputeBox:
    object_width: float | None = None  # m; None: nothing between the fingers
    speed: float = 1.0  # m/s of the opening (fast, for tests)
    reachable: bool = True
    io_error: bool = False
    error_response: bool = False
    stuck_busy: bool = False
    safety_error: bool = False
    hang_seconds: float = 0.0  # each request blocks this long before it is handled
    width: float = 0.110
    writes: list[tuple[int, list[int]]] = field(default_factory=list)
    requests: list[tuple[str, int]] = field(default_factory=list)  # ("write"/"read", address)
    _start: tuple[float, float, float] | None = None  # (t0, from, to)

    # -- pymodbus client API -------------------------------------------------------
    def __call__(self, host: str, port: int, timeout: float) -> FakeComputeBox:
        """Stand in for the client factory ``(host, port, timeout) -> client``."""
        self.host, self.port, self.timeout = host, port, timeout
        return self

    def connect(self) -> bool:
        return self.reachable

    def close(self) -> None:
        self.closed = True

    @property
    def write_count(self) -> int:
        """Write requests received, accepted or not."""
        return sum(kind == "write" for kind, _ in self.requests)

    @property
    def read_count(self) -> int:
        """Read requests received, answered or not."""
        return sum(kind == "read" for kind, _ in self.requests)

    def _arrive(self, kind: str, address: int) -> None:
        self.requests.append((kind, address))
        if self.hang_seconds:
            time.sleep(self.hang_seconds)

    def write_registers(self, address: int, values: list[int], *, device_id: int = 1) -> Response:
        self._arrive("write", address)
        if self.io_error:
            raise ModbusIOError("no response received")
        if device_id != 65 or self.error_response:
            return Response(error=True)
        self.writes.append((address, list(values)))
        if address == 0 and len(values) == 3 and values[2] == 16:
            target = values[1] / 10_000
            if self.object_width is not None and target < self.object_width < self._now_width():
                target = self.object_width
            self._start = (time.monotonic(), self._now_width(), target)
        return Response()

    def read_holding_registers(
        self, address: int, *, count: int = 1, device_id: int = 1
    ) -> Response:
        self._arrive("read", address)
        if self.io_error:
            raise ModbusIOError("no response received")
        if device_id != 65 or self.error_response:
            return Response(error=True)
        regs = {267: round(self._now_width() * 10_000), 268: self._status()}
        return Response([regs.get(a, 0) for a in range(address, address + count)])

    # -- the simulated device ------------------------------------------------------
    def _progress(self) -> tuple[float, bool]:
        if self._start is None:
            return self.width, False
        t0, a, b = self._start
        travel = abs(b - a) / self.speed
        done = time.monotonic() - t0 >= travel
        if done:
            self.width, self._start = b, None
            return b, False
        s = (time.monotonic() - t0) / travel
        return a + (b - a) * s, True

    def _now_width(self) -> float:
        return self._progress()[0]

    def _status(self) -> int:
        width, moving = self._progress()
        bits = 0
        if moving or self.stuck_busy:
            bits |= 1
        if not moving and self.object_width is not None and abs(width - self.object_width) < 1e-4:
            bits |= 1 << 1
        if self.safety_error:
            bits |= 1 << 6
        return bits
