"""How time passes between a frame and the motion it causes: simulated or real.

The loop computes (perception, policy) between reading a frame and moving. On a real cell
the world moves on by itself meanwhile; a simulated world is frozen while Python runs,
so it must be made to run for that time, or a moving target would wait for the loop.
:class:`GraspingSystem <decograsp.loop.system.GraspingSystem>` asks its clock after the
look and after the policy; the answer is how old the frame is by then.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol


class Clock(Protocol):
    """Lets compute time pass in the world; says how much passed."""

    waited_s: float  # seconds the world was made to wait for compute, in all

    def elapse(self, measured: float, share: float) -> float:
        """The loop computed for ``measured`` seconds, ``share`` of a control step's compute.

        Returns:
            The seconds the world moved on meanwhile.
        """
        ...


class WallClock:
    """Real time: the world moved on by itself for exactly the time measured.

    Also the clock of a still simulated scene, where nothing moves while the loop computes.
    """

    waited_s = 0.0  # never makes the world wait

    def elapse(self, measured: float, share: float) -> float:
        """``measured``: the world did not wait for the loop."""
        return measured


class SimulatedClock:
    """A simulated world made to run for the loop's compute time (a moving target moves on).

    Args:
        wait: Runs the world for a number of seconds (``SimWorld.settle``).
        latency: A fixed compute time per control step, seconds, split between the look
            and the policy by ``share`` (1 after the look, 0 after the policy: perception
            is nearly all of it); None: the measured time of each.
    """

    def __init__(self, wait: Callable[[float], None], latency: float | None = None) -> None:
        self.wait, self.latency = wait, latency
        self.waited_s = 0.0  # what the world was made to wait in all (seconds)

    def elapse(self, measured: float, share: float) -> float:
        """Run the world for the latency; the seconds that passed."""
        latency = measured if self.latency is None else self.latency * share
        if latency > 0:
            self.wait(latency)
            self.waited_s += latency
        return latency
