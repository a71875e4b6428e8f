"""What the loop tells a view of it: each look, each choice, each step, each attempt.

A view (:class:`LoopView`) sees the loop as an operator at the cell would want to: the
frame and what perception made of it, the target chosen, where the tracker believes it is
and where the TCP is, what the policy asked for and whether the trigger fired, and how the
attempt ended. :class:`~decograsp.loop.system.GraspingSystem` calls these in that order;
a view only observes (it must not change what it is given). The Rerun view
(:mod:`decograsp.view.rerun_view`) is the one shipped; a view is optional everywhere.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from decograsp.types import Attempt, Detection, Frame, ObjectPose, RobotState


class LoopView:
    """The loop's events, for display or recording.

    This base ignores every event (the view of a loop nobody watches); a view overrides
    the ones it shows.
    """

    def looked(self, frame: Frame, detections: Sequence[Detection]) -> None:
        """A frame was read and perceived (``detections``: none on a tracked-only frame)."""

    def chose(self, target: Detection) -> None:
        """The attempt's target was chosen (again, after a lost target)."""

    def stepped(
        self, tracked: ObjectPose, arm: RobotState, action: np.ndarray, fired: bool
    ) -> None:
        """A control step: the tracked target, the arm, the policy's action, the trigger."""

    def attempted(self, attempt: Attempt) -> None:
        """An attempt ended."""
