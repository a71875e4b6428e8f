"""How the loop's compute time passes in the world (loop/clock.py)."""

import pytest

from decograsp.loop.clock import SimulatedClock, WallClock


def test_real_time_moves_on_by_itself_and_never_waits() -> None:
    clock = WallClock()
    assert clock.elapse(0.12, 1.0) == 0.12 and clock.waited_s == 0.0


def test_a_simulated_world_runs_for_the_measured_or_the_fixed_latency() -> None:
    ran: list[float] = []
    measured = SimulatedClock(ran.append)
    assert measured.elapse(0.08, 1.0) == 0.08 and measured.elapse(0.002, 0.0) == 0.002
    assert ran == [0.08, 0.002]
    # A fixed latency is the whole step's: all of it after the look, none after the policy.
    ran.clear()
    fixed = SimulatedClock(ran.append, latency=0.15)
    assert fixed.elapse(0.01, 1.0) == 0.15 and fixed.elapse(0.01, 0.0) == 0.0
    assert ran == [0.15] and fixed.waited_s == pytest.approx(0.15)
