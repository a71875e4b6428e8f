"""The constant-velocity filter on synthetic tracks with known truth."""

import math

import numpy as np
import pytest

from decograsp.errors import PerceptionError
from decograsp.perception.tracking.kalman import Measurement, MotionFilter

SIGMA = 0.003  # m: a detection's centre error
DT = 0.05  # s: 20 frames a second


def track(
    seconds: float, v: tuple[float, float], seed: int, bounce_at: float | None = None
) -> list[tuple[Measurement, np.ndarray, np.ndarray]]:
    """Noisy measurements of an object sliding at ``v`` (reversed at ``bounce_at``), with truth."""
    rng = np.random.default_rng(seed)
    x, vel, out = np.zeros(2), np.array(v, dtype=float), []
    for k in range(round(seconds / DT) + 1):
        t = k * DT
        if bounce_at is not None and math.isclose(t, bounce_at):
            vel = -vel
        noisy = x + rng.normal(0.0, SIGMA, 2)
        out.append((Measurement(t, float(noisy[0]), float(noisy[1]), SIGMA), x.copy(), vel.copy()))
        x = x + vel * DT
    return out


def follow(
    measurements: list[Measurement], skip: tuple[float, float] = (math.inf, math.inf)
) -> MotionFilter:
    f = MotionFilter(measurements[0])
    for m in measurements[1:]:
        if not skip[0] <= m.time < skip[1]:
            f.update(m)
    return f


@pytest.mark.parametrize("seed", range(3))
def test_at_constant_velocity_it_predicts_within_a_few_millimetres(seed: int) -> None:
    data = track(2.0, (0.08, 0.02), seed)
    f = follow([m for m, _, _ in data])
    _, x, v = data[-1]
    ahead = f.predict(data[-1][0].time + 0.2)  # a descent's lead
    assert np.hypot(*(np.array(ahead.position) - (x + v * 0.2))) < 0.006
    assert np.hypot(*(np.array(ahead.velocity) - v)) < 0.015
    assert f.restarts == 0 and f.rejected == 0


def test_a_bounce_restarts_the_course_and_it_follows_the_new_one() -> None:
    data = track(2.0, (0.08, 0.0), 1, bounce_at=1.0)
    f = MotionFilter(data[0][0])
    for m, x, _ in data[1:]:
        f.update(m)
        if math.isclose(m.time, 1.5):
            e = f.predict(m.time)
            assert np.hypot(*(np.array(e.position) - x)) < 0.006
            assert e.velocity[0] < -0.05  # the new direction, near its speed
    assert f.restarts == 1


def test_through_an_occlusion_the_prediction_holds_and_the_gate_widens() -> None:
    data = track(2.0, (0.05, 0.0), 2)
    f = follow([m for m, _, _ in data if m.time < 1.0])
    before = f.gate_radius(1.0, SIGMA)
    after_gap = f.predict(1.5)
    truth = data[30][1]  # t = 1.5 s
    assert np.hypot(*(np.array(after_gap.position) - truth)) < 0.006
    assert f.gate_radius(1.5, SIGMA) > before
    # The first view after the gap is fused, not taken for a glitch.
    assert f.update(data[30][0]) and f.rejected == 0


def test_a_late_measurement_is_fused_in_its_place() -> None:
    data = [m for m, _, _ in track(1.5, (0.06, -0.03), 3)]
    in_order = follow(data)
    late = MotionFilter(data[0])
    slow = data[20]  # a detection of the frame at 1.0 s that took 150 ms
    for m in data[1:]:
        if m is not slow:
            late.update(m)
        if math.isclose(m.time, slow.time + 0.15):
            assert late.update(slow)
    np.testing.assert_allclose(late.predict(1.5).mean, in_order.predict(1.5).mean, atol=1e-12)
    np.testing.assert_allclose(late.predict(1.5).cov, in_order.predict(1.5).cov, atol=1e-12)


def test_a_glitch_is_not_fused_and_is_dropped_when_the_course_goes_on() -> None:
    data = [m for m, _, _ in track(1.5, (0.05, 0.0), 4)]
    clean = follow(data)
    f = MotionFilter(data[0])
    for m in data[1:]:
        if math.isclose(m.time, 1.0):
            assert not f.update(Measurement(m.time, m.x + 0.10, m.y, SIGMA))  # another object
        f.update(m)
    assert f.rejected == 1 and f.restarts == 0
    assert np.hypot(*np.subtract(f.predict(1.5).position, clean.predict(1.5).position)) < 1e-3


def test_bad_measurements_are_refused_with_a_clear_error() -> None:
    f = MotionFilter(Measurement(0.0, 0.0, 0.0, SIGMA))
    with pytest.raises(PerceptionError, match="finite"):
        f.update(Measurement(0.1, math.nan, 0.0, SIGMA))
    with pytest.raises(PerceptionError, match="sigma"):
        f.update(Measurement(0.1, 0.0, 0.0, 0.0))
