"""Streamed TCP velocity, as a UR controller runs ``speedL``: motion at camera rate.

A blocking ``moveL`` per control step makes the arm stop and start on every frame (about
0.85 s per 3 cm step at the UR5's accelerations), so a moving target gets away between
frames. Streamed, the loop sends a velocity on every frame and returns at once; the
controller accelerates toward it under its caps and keeps it until the next command. A
command lasts ``hold`` seconds: if none follows (the loop stalled or died), the arm brakes
to a stop, like ur_rtde's ``speedL(xd, a, t)`` whose ``t`` runs out.

:class:`VelocityRamp` is that controller's setpoint, shared by the simulated arm (which
tracks it with its joint servos at the controller's rate) and the tests; the real arm's
controller runs its own. The safety layer bounds each command first
(:meth:`~decograsp.robots.safety.SafetyLimits.clamp_velocity`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from decograsp.robots.motion import ANGULAR_PER_LINEAR
from decograsp.robots.safety import CartesianTarget, TcpVelocity

CONTROL_PERIOD = 0.008  # s: a UR5 (CB3) controller's 125 Hz
STREAM_HOLD = 0.3  # s: how long one command lasts when the loop sends no other


@dataclass
class VelocityRamp:
    """The setpoint of a streamed motion: the velocity ramps, the pose integrates it.

    Args:
        setpoint: Where the TCP is when the stream starts.
        acceleration: Linear acceleration cap, m/s^2 (rotation: ``ANGULAR_PER_LINEAR`` times
            that, in rad/s^2, as for ``moveL``).
    """

    setpoint: CartesianTarget
    acceleration: float
    velocity: TcpVelocity = field(default_factory=TcpVelocity)
    command: TcpVelocity = field(default_factory=TcpVelocity)
    deadline: float = -math.inf

    def send(self, command: TcpVelocity, until: float) -> None:
        """Move toward ``command`` from now on; brake to a stop after ``until``."""
        self.command, self.deadline = command, until

    @property
    def moving(self) -> bool:
        """The setpoint still moves (or is commanded to)."""
        return any(v != 0.0 for v in (*self.velocity.values(), *self.command.values()))

    def advance(self, now: float, dt: float) -> CartesianTarget:
        """The setpoint ``dt`` seconds on, at simulated (or controller) time ``now``."""
        if now >= self.deadline:
            self.command = TcpVelocity()
        v, c = self.velocity, self.command
        dv = (c.vx - v.vx, c.vy - v.vy, c.vz - v.vz)
        step = self.acceleration * dt
        norm = math.sqrt(sum(d * d for d in dv))
        f = 1.0 if norm <= step else step / norm
        spin = ANGULAR_PER_LINEAR * step
        dw = min(max(c.vyaw - v.vyaw, -spin), spin)
        v = TcpVelocity(v.vx + f * dv[0], v.vy + f * dv[1], v.vz + f * dv[2], v.vyaw + dw)
        p = self.setpoint
        self.setpoint = CartesianTarget(
            p.x + v.vx * dt, p.y + v.vy * dt, p.z + v.vz * dt, p.yaw + v.vyaw * dt
        )
        self.velocity = v
        return self.setpoint
