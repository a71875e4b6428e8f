"""Where a tracked object is and how fast it moves: a constant-velocity Kalman filter.

The state is the object's planar position and velocity in the table frame,
``(x, y, vx, vy)``; between measurements it moves on at constant velocity, with white
acceleration noise of spectral density ``accel**2`` (a turn, a push, a belt's jerk). Each
measurement is a position with its own standard deviation (a Mask R-CNN detection, a
tracker update) and **the capture time of its frame**, not the time it was processed: a
detection that took 150 ms is fused where the object was when the frame was taken, and the
prediction is then carried to now. A measurement older than the last one fused (a slow
detection that arrives after faster tracker updates of later frames) is put in its place
and the measurements since are fused again, so the order of arrival never matters.

Two rules cover what the old tracker handled with one constant per incident:

- **gate**: a measurement whose innovation is beyond ``gate`` standard deviations of its
  predicted spread is not fused at once. It is a glitch (another object, a mask cut by
  the arm) unless the next one agrees with it: then the object changed course (the
  sliding mouse at an edge), and the filter restarts from the two.
- the **spread** grows while nothing is measured (an occlusion), so the gate widens by
  itself, and velocity is only as certain as the measurements made it.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from decograsp.errors import PerceptionError

HISTORY = 40  # measurements kept for refiltering a late one; older ones are folded in


@dataclass(frozen=True)
class FilterNoise:
    """The filter's noise model.

    Attributes:
        accel: Standard deviation of the object's acceleration per sqrt-second, m/s^2.
        position: Initial position spread when the filter starts, m.
        speed: Initial velocity spread (nothing known yet), m/s.
        gate: Innovations beyond this many standard deviations wait for confirmation.
    """

    accel: float = 0.02
    position: float = 0.005
    speed: float = 0.1
    gate: float = 3.5


@dataclass(frozen=True)
class Measurement:
    """One position measurement: where the object was at ``time``.

    Attributes:
        time: Capture time of the frame it comes from, seconds.
        x: Table-frame x, metres.
        y: Table-frame y, metres.
        sigma: Its standard deviation along each axis, metres.
    """

    time: float
    x: float
    y: float
    sigma: float


@dataclass(frozen=True)
class Estimate:
    """The filter's belief at one time: mean ``(x, y, vx, vy)`` and its covariance."""

    time: float
    mean: NDArray[np.float64]
    cov: NDArray[np.float64]

    @property
    def position(self) -> tuple[float, float]:
        """``(x, y)``, metres."""
        return float(self.mean[0]), float(self.mean[1])

    @property
    def velocity(self) -> tuple[float, float]:
        """``(vx, vy)``, m/s."""
        return float(self.mean[2]), float(self.mean[3])

    @property
    def spread(self) -> float:
        """Standard deviation of the position, the larger axis, metres."""
        return math.sqrt(float(np.linalg.eigvalsh(self.cov[:2, :2]).max()))


def _transition(dt: float, accel: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The constant-velocity model over ``dt``: transition F and process noise Q."""
    f = np.eye(4)
    f[0, 2] = f[1, 3] = dt
    q1 = accel**2 * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    q = np.zeros((4, 4))
    q[np.ix_([0, 2], [0, 2])] = q1
    q[np.ix_([1, 3], [1, 3])] = q1
    return f, q


_H = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])


@dataclass
class MotionFilter:
    """Fuses timestamped position measurements of one object; predicts it at any time.

    Args:
        first: The first measurement (the detection the object was chosen by).
        noise: The noise model.
        velocity: A velocity known already (the same object chosen again), m/s; its
            spread is then the measurement's over a tenth of a second.
    """

    first: Measurement
    noise: FilterNoise = field(default_factory=FilterNoise)
    velocity: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        self._anchor = self._start(self.first, self.velocity)
        self._fused: list[Measurement] = []  # after the anchor's, in time order
        self._state = self._anchor
        self._pending: Measurement | None = None  # out of the gate, awaiting confirmation
        self.fused = 1  # measurements fused since the start (or the last restart)
        self.rejected = 0  # measurements dropped as glitches
        self.restarts = 0  # course changes: restarts from two measurements off the course

    # ------------------------------------------------------------------------ queries
    @property
    def last_time(self) -> float:
        """Capture time of the latest measurement fused, seconds."""
        return self._state.time

    def predict(self, time: float) -> Estimate:
        """The belief at ``time``, from every measurement fused up to then.

        A time before the latest measurement (a late detection's frame) is answered from
        the measurements before it, as far back as the history keeps.
        """
        return self._propagate(self._state_until(time), time)

    def significant_velocity(self, significance: float) -> tuple[float, float]:
        """The velocity, m/s, where it is ``significance`` deviations from zero; else zero.

        The deviation is the estimate's along its own direction. So a still object seen a
        few millimetres off once is not set moving, and a moving one is known as soon as
        its views agree. A velocity handed on at the start (the same object chosen again)
        is believed as it is until a measurement has been fused with it.
        """
        if self.velocity is not None and self.fused <= 1 and self.restarts == 0:
            return self.velocity
        e = self.predict(self.last_time)
        v = np.array(e.velocity)
        speed = float(np.linalg.norm(v))
        if speed == 0.0:
            return 0.0, 0.0
        u = v / speed
        sigma = float(np.sqrt(u @ e.cov[2:, 2:] @ u))
        return (float(v[0]), float(v[1])) if speed >= significance * sigma else (0.0, 0.0)

    def gate_radius(self, time: float, sigma: float) -> float:
        """How far from the prediction a measurement of ``sigma`` may fall and be fused, m."""
        spread = self.predict(time).spread
        return self.noise.gate * math.hypot(spread, sigma)

    # ------------------------------------------------------------------------ updates
    def update(self, m: Measurement) -> bool:
        """Fuse ``m`` in time order; False when it waits as a possible glitch.

        A measurement out of the gate is held; the next one fused decides: within the gate
        of the held one's motion (both out of the old course) the filter restarts from the
        two; otherwise the held one is dropped (:attr:`rejected`).
        """
        if not all(math.isfinite(v) for v in (m.time, m.x, m.y)) or m.sigma <= 0:
            raise PerceptionError(f"a measurement must be finite with sigma > 0, got {m}")
        if m.time < self._anchor.time:
            return False  # older than anything still kept: nothing to learn from it
        if self._inside_gate(m):
            self._insert(m)
            if self._pending is not None and m.time >= self._pending.time:
                self._pending, self.rejected = None, self.rejected + 1
            return True
        held = self._pending
        if held is not None and m.time > held.time and self._confirms(held, m):
            self._restart(held, m)
            return True
        if held is not None:
            self.rejected += 1
        self._pending = m
        return False

    # ---------------------------------------------------------------------- internals
    def _start(self, m: Measurement, velocity: tuple[float, float] | None) -> Estimate:
        n = self.noise
        v, v_sigma = (velocity, m.sigma / 0.1) if velocity is not None else ((0.0, 0.0), n.speed)
        p = math.hypot(m.sigma, n.position)
        return Estimate(m.time, np.array([m.x, m.y, *v]), np.diag([p, p, v_sigma, v_sigma]) ** 2)

    def _propagate(self, e: Estimate, time: float) -> Estimate:
        dt = max(0.0, time - e.time)
        if dt == 0.0:
            return e
        f, q = _transition(dt, self.noise.accel)
        return Estimate(time, f @ e.mean, f @ e.cov @ f.T + q)

    def _fuse(self, e: Estimate, m: Measurement) -> Estimate:
        e = self._propagate(e, m.time)
        r = np.eye(2) * m.sigma**2
        s = _H @ e.cov @ _H.T + r
        k = e.cov @ _H.T @ np.linalg.inv(s)
        innovation = np.array([m.x, m.y]) - _H @ e.mean
        cov = (np.eye(4) - k @ _H) @ e.cov
        return Estimate(m.time, e.mean + k @ innovation, (cov + cov.T) / 2)

    def _state_until(self, time: float) -> Estimate:
        """The belief after the measurements fused up to ``time``, at the last one's time."""
        if time >= self._state.time:
            return self._state
        e = self._anchor
        for m in self._fused:
            if m.time > time:
                break
            e = self._fuse(e, m)
        return e

    def _inside_gate(self, m: Measurement) -> bool:
        e = self.predict(m.time)
        s = _H @ e.cov @ _H.T + np.eye(2) * m.sigma**2
        d = np.array([m.x, m.y]) - _H @ e.mean
        return float(d @ np.linalg.solve(s, d)) <= self.noise.gate**2

    def _insert(self, m: Measurement) -> None:
        self.fused += 1
        times = [f.time for f in self._fused]
        at = bisect.bisect_right(times, m.time)
        self._fused.insert(at, m)
        if at == len(self._fused) - 1:
            self._state = self._fuse(self._state, m)
        else:  # a late one: fuse them all again in time order
            e = self._anchor
            for f in self._fused:
                e = self._fuse(e, f)
            self._state = e
        while len(self._fused) > HISTORY:  # fold the oldest into the anchor
            self._anchor = self._fuse(self._anchor, self._fused.pop(0))

    def _confirms(self, held: Measurement, m: Measurement) -> bool:
        """Whether ``m`` is where an object seen at ``held``, speed unknown, may be."""
        return MotionFilter(held, self.noise)._inside_gate(m)

    def _restart(self, held: Measurement, m: Measurement) -> None:
        start = self._start(held, None)
        self._anchor, self._fused, self._pending = start, [], None
        self.restarts, self.fused = self.restarts + 1, 1
        self._state = start
        self._insert(m)
