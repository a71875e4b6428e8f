"""Where a cell's time goes: each second of a pick charged to one phase.

The arm marks the phases of its own motions (descent, close, lift, carry, release,
return) and the loop its own (approach, perception); a :class:`Timeline` charges the time
between two marks to the phase that was running, so that the phases of a run add up to
its whole duration on the cell's clock. The simulated cell's clock is the trial's
simulated time with the loop's compute charged as a real cell would wait for it
(:meth:`decograsp.experiments.sim_cell.SimCell.tally`); a real cell's is wall time.
``benchmarks/cycle_time.py`` breaks picks down by phase with it.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from enum import StrEnum


class Phase(StrEnum):
    """The phases of a pick, in the order they come."""

    perception = "perception"  # the arm waits for a look (Mask R-CNN) or the policy
    approach = "approach"  # to the hover point and the policy's steps over the target
    descent = "descent"  # the fingers set to their opening, down to the grasp height
    close = "close"  # the fingers closing on the object
    lift = "lift"  # up to the lift height, and the check that something rose
    carry = "carry"  # over to the drop zone
    release = "release"  # the fingers opening there, the object settling
    ret = "return"  # back over the table (home), after a pick or a miss


class Timeline:
    """Seconds per phase on a cell's clock; a no-op without one.

    Args:
        now: The cell's clock, seconds (None: nothing is recorded).
    """

    def __init__(self, now: Callable[[], float] | None = None) -> None:
        self.now = now
        self.seconds: dict[str, float] = {}
        self._phase: Phase | None = None
        self._since = 0.0

    @property
    def phase(self) -> Phase | None:
        """The phase running now (None: none is)."""
        return self._phase

    def enter(self, phase: Phase | None) -> None:
        """Charge the time since the last mark to the running phase; ``phase`` runs now."""
        if self.now is None:
            return
        t = self.now()
        if self._phase is not None:
            key = self._phase.value
            self.seconds[key] = self.seconds.get(key, 0.0) + max(t - self._since, 0.0)
        self._phase, self._since = phase, t

    @contextlib.contextmanager
    def during(self, phase: Phase | None) -> Iterator[None]:
        """Run ``phase`` for the block, then the phase that ran before it."""
        before = self._phase
        self.enter(phase)
        try:
            yield
        finally:
            self.enter(before)

    def stop(self) -> dict[str, float]:
        """End the running phase; the seconds of every phase so far."""
        self.enter(None)
        return dict(self.seconds)
