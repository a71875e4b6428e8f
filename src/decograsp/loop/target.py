"""What one attempt knows about its target, as the loop follows it."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from decograsp.perception.tracking.base import Tracker
from decograsp.policy.action import GraspTrigger
from decograsp.types import Detection

Look = tuple[float, float]  # seconds of the camera read and of perception


@dataclass
class AttemptTarget:
    """What one attempt knows about its target."""

    chosen: Detection
    tracker: Tracker
    instance: str | None  # ground truth (simulation), for scoring
    redetections: int
    depth: np.ndarray | None  # of the frame it was chosen in
    trigger: GraspTrigger = field(default_factory=GraspTrigger)
    compute: list[float] = field(default_factory=list)  # perception + policy per step

    @property
    def compute_ms(self) -> float:
        """Median compute time per step, milliseconds."""
        return round(1000 * float(np.median(self.compute)), 1) if self.compute else math.nan
