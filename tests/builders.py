"""Builders of the records many tests need, with defaults no test depends on unless it says.

Imported as ``from builders import ...`` (``tests/`` is on the path through its conftest).
"""

from __future__ import annotations

from pathlib import Path

from decograsp.types import Attempt, Detection, ObjectPose, Outcome

MODELS = Path(__file__).resolve().parents[1] / "models"
SHIPPED_POLICY = MODELS / "policy"
SHIPPED_PERCEPTION = MODELS / "perception"


def det(
    cls: str,
    x: float,
    y: float,
    *,
    ratio: float = 1.0,
    score: float = 0.9,
    pixels: int = 1000,
    theta: float = 0.3,
    ambiguous: bool = False,
) -> Detection:
    """A detection of ``cls`` at ``(x, y)`` on the table, maskless, off the image border."""
    return Detection(cls, score, ObjectPose(x, y, theta), ratio, ambiguous, pixels, False)


def attempt(
    target_class: str = "corn", outcome: str = Outcome.GRASPED, **fields: object
) -> Attempt:
    """An attempt that took 3 steps of 1 ms; ``success`` follows ``outcome`` unless given."""
    fields.setdefault("success", outcome == Outcome.GRASPED)
    fields.setdefault("steps", 3)
    fields.setdefault("compute_ms", 1.0)
    return Attempt(target_class=target_class, outcome=Outcome(outcome), **fields)  # type: ignore[arg-type]


def grasped(name: str = "corn", **fields: object) -> Attempt:
    """An attempt that grasped its target ``name`` and carried it to the drop zone."""
    target = {"held": name, "target_instance": name, "lifted": (name,), "removed": (name,)}
    return attempt(name, **{**target, **fields})
