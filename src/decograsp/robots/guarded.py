"""Driver calls under a deadline, each on its own daemon thread (the real-cell adapters).

Vendor drivers block without a deadline of their own (a ur_rtde constructor waits for the
controller; a motion call waits for the motion). :meth:`GuardedCalls.call` runs one call on
a fresh **daemon** thread and waits at most the deadline, so a hung call can neither block
the caller past it nor keep the process alive at exit (``concurrent.futures`` worker threads
are joined at interpreter exit, which is why they are not used). A thread per call also
means a stop sent after a motion call hung runs at once, not queued behind the stuck call.

A call that missed its deadline is abandoned, not killed (Python cannot kill a thread):
:meth:`GuardedCalls.still_running` names those still inside the driver, so a recovery can
refuse to talk to a driver that is still busy with an old call.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from typing import Any

from decograsp.errors import ConfigError


class CallFailed(Exception):
    """A guarded call raised (any exception) or did not return within its deadline."""


class GuardedCalls:
    """Runs driver calls under one deadline and remembers the ones it had to abandon.

    Args:
        deadline: Longest one call may take, seconds (finite, positive).
    """

    def __init__(self, deadline: float) -> None:
        if not (math.isfinite(deadline) and deadline > 0):
            raise ConfigError(
                f"driver deadline must be a finite number of seconds > 0, got {deadline}"
            )
        self.deadline = deadline
        self._abandoned: list[tuple[str, threading.Thread]] = []
        self._lock = threading.Lock()

    def call(
        self, what: str, fn: Callable[..., Any], *args: Any, deadline: float | None = None
    ) -> Any:
        """``fn(*args)`` on a daemon thread; its value, or :class:`CallFailed` saying why not.

        Args:
            what: The call's name, for the message.
            fn: The driver call.
            *args: Its arguments.
            deadline: Overrides the default deadline for this call (e.g. a shorter wait
                for a stop while closing).
        """
        limit = self.deadline if deadline is None else deadline
        outcome: dict[str, Any] = {}
        done = threading.Event()

        def run() -> None:
            try:
                outcome["value"] = fn(*args)
            except BaseException as e:  # the driver's own exception types vary (pybind, I/O)
                outcome["error"] = e
            finally:
                done.set()

        worker = threading.Thread(target=run, name=f"driver call {what}", daemon=True)
        try:
            worker.start()
        except RuntimeError as e:  # no thread to be had: nothing was sent
            raise CallFailed(f"{what} could not start: {e}") from None
        finished = False
        try:
            finished = done.wait(limit)
        finally:  # also when the wait itself is interrupted (Ctrl-C): the call is left running
            if not finished:
                with self._lock:
                    self._abandoned.append((what, worker))
        if not finished:
            raise CallFailed(f"{what} did not return within {limit:g} s")
        if "error" in outcome:
            e = outcome["error"]
            raise CallFailed(f"{what} failed: {type(e).__name__}: {e}") from e
        return outcome["value"]

    def still_running(self) -> list[str]:
        """Names of abandoned calls whose threads are still inside the driver."""
        with self._lock:
            self._abandoned = [(w, t) for w, t in self._abandoned if t.is_alive()]
            return [w for w, _ in self._abandoned]
