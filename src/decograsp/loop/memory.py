"""What a clearing run remembers: the grasps that failed, by object.

Repeating a failed grasp unchanged is a known trap of clearing heaps; remembering the
failures roughly doubled picks per hour over Dex-Net (Sanders et al., 2020). The loop
keeps one :class:`FailureMemory` per cleared table:

- an attempt's target is a remembered object when it is of the same class within
  ``MATCH_RADIUS`` of where that object was last chosen (a failed grasp may nudge it);
- the next attempt on it takes a grasp variant not yet tried on it
  (:data:`~decograsp.loop.landing.VARIANTS`: another yaw, offset or height);
- once it has failed ``DEFER_AFTER`` times the other objects go first (:meth:`prefer`),
  and once it has failed ``max_tries`` times it is not chosen again: a table whose every
  object is spent has nothing left to grasp.

A successful grasp forgets its target: it left the table.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from decograsp.perception.choose import Chooser
from decograsp.types import Detection

MATCH_RADIUS = 0.04  # m
DEFER_AFTER = 2  # failures after which the other objects go first
MAX_TRIES = 3  # failures after which an object is no longer chosen


@dataclass
class Remembered:
    """One object that a grasp failed on.

    Attributes:
        class_name: Its class as perceived when it was chosen.
        x: Where it was last chosen, table frame, metres.
        y: Same.
        failures: Failed attempts on it.
        tried: The grasp variants tried on it.
    """

    class_name: str
    x: float
    y: float
    failures: int = 0
    tried: set[int] = field(default_factory=set)


@dataclass
class FailureMemory:
    """The failed grasps of one table (see the module docstring).

    Attributes:
        match_radius: Metres within which a detection of the same class is the object.
        defer_after: Failures after which the other objects go first.
        max_tries: Failures after which an object is not chosen again.
        objects: What is remembered.
    """

    match_radius: float = MATCH_RADIUS
    defer_after: int = DEFER_AFTER
    max_tries: int = MAX_TRIES
    objects: list[Remembered] = field(default_factory=list)

    def find(self, d: Detection) -> Remembered | None:
        """The remembered object ``d`` is, if any (the nearest one of its class)."""
        near = [
            r
            for r in self.objects
            if r.class_name == d.class_name
            and math.hypot(r.x - d.pose.x, r.y - d.pose.y) <= self.match_radius
        ]
        return min(near, key=lambda r: math.hypot(r.x - d.pose.x, r.y - d.pose.y), default=None)

    def failures(self, d: Detection) -> int:
        """How often grasps of ``d`` have failed."""
        r = self.find(d)
        return 0 if r is None else r.failures

    def tried(self, d: Detection) -> frozenset[int]:
        """The grasp variants tried on ``d``."""
        r = self.find(d)
        return frozenset() if r is None else frozenset(r.tried)

    def record(self, d: Detection, variant: int | None, success: bool) -> None:
        """An attempt on ``d`` ended; ``variant``: the grasp tried (None: no grasp made)."""
        r = self.find(d)
        if success:
            if r is not None:
                self.objects.remove(r)
            return
        if r is None:
            r = Remembered(d.class_name, d.pose.x, d.pose.y)
            self.objects.append(r)
        r.x, r.y = d.pose.x, d.pose.y
        r.failures += 1
        if variant is not None:
            r.tried.add(variant)

    def prefer(self, choose: Chooser) -> Chooser:
        """``choose`` applied to the least failed group of detections.

        Objects with fewer than ``defer_after`` failures form one group; above it, each
        failure count its own, fewest first. Objects at ``max_tries`` are never chosen.
        """

        def rank(d: Detection) -> int:
            n = self.failures(d)
            return 0 if n < self.defer_after else n

        def chooser(detections: Sequence[Detection]) -> Detection | None:
            open_ = [d for d in detections if self.failures(d) < self.max_tries]
            for level in sorted({rank(d) for d in open_}):
                chosen = choose([d for d in open_ if rank(d) == level])
                if chosen is not None:
                    return chosen
            return None

        return chooser
