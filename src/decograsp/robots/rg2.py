"""OnRobot RG2 gripper through the Compute Box's Modbus TCP server (the ``real`` extra).

Registers (device id 65): 0 target force (0.1 N), 1 target width (0.1 mm, 0..1100),
2 control (16 = grip with offset), 267 actual width (0.1 mm), 268 status bits (0 busy,
1 grip detected, 3 and 5 safety switch triggered, 6 safety error). Units are converted
only in :mod:`decograsp.robots.units`.

Faults end in :class:`~decograsp.errors.GripperError`, never in a silent retry: a Modbus
error response or I/O failure (any exception), a request past its deadline, a busy bit that
stays set past ``busy_timeout``, or a safety bit. The pymodbus client is made with
``retries=0`` for the same reason. Every fault is **latched**: from then on every command
raises ``GripperError`` without a Modbus request, until an operator has cleared the cause
and called :meth:`RG2Gripper.recover`. Each request runs on a daemon thread under a
deadline (:mod:`decograsp.robots.guarded`), so a wedged client cannot block the caller or
keep the process alive.

The URScript route (``rg_grip()`` sent to the controller's port 30002) is not used: a
script sent there replaces the running program, which kills ur_rtde's control script.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from decograsp.devices import Closing
from decograsp.errors import GripperError, MissingDependency
from decograsp.robots.guarded import CallFailed, GuardedCalls
from decograsp.robots.units import metres_to_rg2, newtons_to_rg2, rg2_to_metres

DEVICE_ID = 65
REG_FORCE, REG_WIDTH, REG_CONTROL = 0, 1, 2
REG_ACTUAL_WIDTH, REG_STATUS = 267, 268
GRIP_WITH_OFFSET = 16
BUSY, GRIP_DETECTED, SAFETY_1, SAFETY_2, SAFETY_ERROR = 0, 1, 3, 5, 6
MAX_WIDTH = 0.110  # m
FORCE_RANGE = (3.0, 40.0)  # N
POLL_PERIOD = 0.02  # s between status reads while busy
REQUEST_MARGIN = 1.0  # s past pymodbus's own timeout before a request is abandoned


@dataclass(frozen=True)
class RG2Status:
    """One reading of the gripper.

    Attributes:
        width: Opening between the fingertips, metres.
        busy: A motion is in progress.
        grip_detected: The fingers stopped on an object (the success signal).
        safety_fault: A safety switch or the safety error bit is set.
    """

    width: float
    busy: bool
    grip_detected: bool
    safety_fault: bool


def _pymodbus_client(host: str, port: int, timeout: float) -> Any:
    try:
        from pymodbus.client import ModbusTcpClient
    except ImportError:
        raise MissingDependency(
            "the RG2 adapter needs pymodbus: pip install 'decograsp[real]'"
        ) from None
    return ModbusTcpClient(host, port=port, timeout=timeout, retries=0)


class RG2Gripper(Closing):
    """The RG2 over Modbus TCP. Nothing is opened until :meth:`connect`.

    Args:
        host: Compute Box address.
        port: Modbus TCP port.
        timeout: Per-request timeout, seconds (pymodbus's; a request is abandoned, and the
            gripper faulted, after ``timeout + REQUEST_MARGIN``).
        busy_timeout: Longest a motion may keep the busy bit set, seconds.
        client_factory: ``(host, port, timeout) -> client`` with pymodbus's client API
            (tests pass a fake Compute Box).
    """

    def __init__(
        self,
        host: str,
        port: int = 502,
        timeout: float = 1.0,
        busy_timeout: float = 5.0,
        client_factory: Callable[[str, int, float], Any] = _pymodbus_client,
    ) -> None:
        self.host, self.port, self.timeout, self.busy_timeout = host, port, timeout, busy_timeout
        self._factory = client_factory
        self._client: Any = None
        self._fault: str | None = None
        self._guard = GuardedCalls(timeout + REQUEST_MARGIN)

    # ------------------------------------------------------------------ connection
    def connect(self) -> RG2Gripper:
        """Open the Modbus connection and read the gripper once (a safety bit faults it)."""
        client = self._factory(self.host, self.port, self.timeout)  # no I/O yet
        if not self._guard_request("connect", client.connect):
            raise GripperError(f"cannot reach the Compute Box at {self.host}:{self.port}")
        self._client = client
        if self.status().safety_fault:
            raise self._latch("the gripper reports a safety fault; clear it on the Compute Box")
        return self

    def close(self) -> None:
        """Close the connection (the gripper keeps its last command); never raises."""
        client, self._client = self._client, None
        if client is not None:
            with contextlib.suppress(CallFailed):  # closing anyway: nothing more to send
                self._guard.call("Modbus close", client.close)

    @property
    def fault(self) -> str | None:
        """The latched fault, or None while the gripper accepts commands."""
        return self._fault

    def _latch(self, fault: str) -> GripperError:
        self._fault = fault
        return GripperError(f"{fault}; the gripper accepts no commands until recover()")

    def _guard_request(self, what: str, fn: Callable[..., Any], *args: Any) -> Any:
        try:
            return self._guard.call(what, fn, *args)
        except CallFailed as e:
            raise GripperError(f"Modbus {e}") from None

    def _call(self, method: str, *args: Any, **kwargs: Any) -> Any:
        """One Modbus request, refused while faulted; any failure latches a fault."""
        if self._client is None:
            raise GripperError("gripper not connected: call connect() first")
        if self._fault is not None:
            raise GripperError(f"gripper faulted ({self._fault}); call recover() after clearing it")
        return self._request(method, *args, **kwargs)

    def _request(self, method: str, *args: Any, **kwargs: Any) -> Any:
        what = method.split("_")[0]
        request = getattr(self._client, method)
        try:
            response = self._guard.call(what, lambda: request(*args, device_id=DEVICE_ID, **kwargs))
        except CallFailed as e:  # pymodbus raises ModbusException subclasses on I/O errors
            raise self._latch(f"Modbus {e}") from None
        if response.isError():
            raise self._latch(f"Modbus {what} answered with an error: {response}")
        return response

    def recover(self) -> RG2Status:
        """Operator-initiated: read the status once; clear the fault only if it is healthy.

        Raises:
            GripperError: not connected, a request still stuck in the client, the read
                failed, or the gripper still reports a safety fault or busy (the fault is
                kept in every case).
        """
        if self._client is None:
            raise GripperError("gripper not connected: call connect() first")
        stuck = self._guard.still_running()
        if stuck:
            raise GripperError(
                f"Modbus {', '.join(stuck)} is still running: close() and connect again"
            )
        status = self._decode(self._request("read_holding_registers", REG_ACTUAL_WIDTH, count=2))
        if status.safety_fault:
            raise self._latch(
                "the gripper still reports a safety fault; clear it on the Compute Box"
            )
        if status.busy:
            raise self._latch("the gripper still reports busy; check it on the Compute Box")
        self._fault = None
        return status

    # --------------------------------------------------------------------- reading
    def status(self) -> RG2Status:
        """Width and status bits, read in one request."""
        return self._decode(self._call("read_holding_registers", REG_ACTUAL_WIDTH, count=2))

    @staticmethod
    def _decode(r: Any) -> RG2Status:
        width, bits = r.registers
        return RG2Status(
            width=rg2_to_metres(width),
            busy=bool(bits >> BUSY & 1),
            grip_detected=bool(bits >> GRIP_DETECTED & 1),
            safety_fault=bool(bits & (1 << SAFETY_1 | 1 << SAFETY_2 | 1 << SAFETY_ERROR)),
        )

    # ----------------------------------------------------------------------- motion
    def move(self, width: float, force: float) -> RG2Status:
        """Drive the fingers to ``width`` (m) with at most ``force`` (N); wait until done.

        Raises:
            GripperError: out-of-range request (nothing sent), Modbus fault, safety
                fault, or the busy bit still set after ``busy_timeout``.
        """
        if not (0.0 <= width <= MAX_WIDTH):
            raise GripperError(f"width {width} m outside [0, {MAX_WIDTH}] m: not sent")
        if not (FORCE_RANGE[0] <= force <= FORCE_RANGE[1]):
            raise GripperError(f"force {force} N outside {FORCE_RANGE} N: not sent")
        self._call(
            "write_registers",
            REG_FORCE,
            [newtons_to_rg2(force), metres_to_rg2(width), GRIP_WITH_OFFSET],
        )
        return self.wait_idle()

    def wait_idle(self) -> RG2Status:
        """Poll until the busy bit clears (at most ``busy_timeout``)."""
        deadline = time.monotonic() + self.busy_timeout
        # The Compute Box raises busy a moment after the command: give it one period.
        time.sleep(POLL_PERIOD)
        while True:
            status = self.status()
            if status.safety_fault:
                raise self._latch("the gripper reports a safety fault; clear it on the Compute Box")
            if not status.busy:
                return status
            if time.monotonic() > deadline:
                raise self._latch(
                    f"gripper still busy after {self.busy_timeout} s (stuck busy bit?)"
                )
            time.sleep(POLL_PERIOD)

    def open(self, force: float = 20.0) -> RG2Status:
        """Open fully."""
        return self.move(MAX_WIDTH, force)

    def grip(self, force: float = 40.0) -> bool:
        """Close with ``force``; True if the fingers stopped on an object (grip detected)."""
        return self.move(0.0, force).grip_detected
