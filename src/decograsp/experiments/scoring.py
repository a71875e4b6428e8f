"""What happened in a trial, from the simulator's ground truth, and the rates over trials.

The definitions live here, once; ``docs/experiments.md`` and the report's legend quote
:data:`DEFINITIONS`. A grasp is scored on its *target*: the ground-truth instance the
chosen detection was (:func:`instance_of`). Every object of a trial ends with one fate
(:class:`~decograsp.types.Fate`, :func:`object_fates`). Records of a real cell carry what
the hardware knows (the gripper held something) and no ground truth; their rates fall back
to that, and the report says so.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from decograsp.cameras.model import PinholeCamera
from decograsp.experiments.records import Rates, Summary, TrialRecord
from decograsp.experiments.specs import ExperimentSpec, Task
from decograsp.types import Attempt, Detection, Fate, ObjectState

DEFINITIONS: tuple[tuple[str, str], ...] = (
    (
        "grasp_success",
        "grasps that lifted the chosen target's instance / grasps executed (the paper's "
        "and VPG's count; a lifted neighbour is a miss)",
    ),
    ("lifted_any", "grasps that lifted something / grasps executed"),
    (
        "no_grasp_rate",
        "attempts that ended without a grasp (target lost, step limit, a named class not "
        "found) / attempts",
    ),
    (
        "remove_completion",
        "trials in which every object reached the drop zone (one on the floor or out of "
        "the camera's view is not removed) / trials",
    ),
    (
        "strict_completion",
        "trials in which every object was removed by a grasp that targeted it (none "
        "carried off beside another) / trials",
    ),
    (
        "success_rate",
        "trials that reached their goal / trials: the target lifted (single, moving), "
        "every object removed (clearing), every named target grasped (semantic); a "
        "trial that ended in a fault (a safety stop, a physics fault, an error) failed",
    ),
    ("named_success", "named targets grasped (right class) / named targets asked for"),
    (
        "recovery_rate",
        "disturbed trials that reached their goal / disturbed trials (undisturbed "
        "failures shown beside it)",
    ),
    (
        "picks_per_hour",
        "grasps that removed an object per simulated hour (arm motion at the real "
        "UR5's speeds plus the loop's measured compute time)",
    ),
)


def instance_of(detection: Detection, ids: NDArray[np.int32], names: Sequence[str]) -> str | None:
    """The ground-truth instance a detection is: the one most of its mask lies on.

    ``ids`` is the frame's instance-id image (-1: background). None when no instance
    holds at least half of the mask (a phantom, or a mask across several objects).
    """
    mask = detection.mask
    if mask is None or not mask.any():
        return None
    su, sv = detection.mask_scale
    h, w = mask.shape
    rows = np.minimum(((np.arange(h) + 0.5) * sv).astype(int), ids.shape[0] - 1)
    cols = np.minimum(((np.arange(w) + 0.5) * su).astype(int), ids.shape[1] - 1)
    under = ids[np.ix_(rows, cols)][mask]
    counts = np.bincount(under[under >= 0], minlength=len(names))
    best = int(np.argmax(counts)) if counts.size else -1
    if best < 0 or 2 * counts[best] < under.size:
        return None
    return names[best]


def object_fates(
    names: Sequence[str],
    attempts: Sequence[Attempt],
    state: Callable[[str], ObjectState],
    in_view: Callable[[ObjectState], bool],
) -> dict[str, Fate]:
    """One fate per object of a trial, from its attempts and the world's state.

    Args:
        names: The instances on the table when the trial began.
        attempts: The trial's attempts (``target_instance``, ``removed``).
        state: Ground truth of an instance now (``SimWorld.object_state``).
        in_view: Whether an object on the table is inside the camera's image.
    """
    remover = {n: a for a in attempts for n in a.removed or ()}
    fates: dict[str, Fate] = {}
    for name in names:
        if name in remover:
            own = remover[name].target_instance == name
            fates[name] = Fate.GRASPED if own else Fate.LIFTED_WITH_OTHER
            continue
        s = state(name)
        fates[name] = (
            Fate.FELL_OFF if not s.on_table else Fate.LEFT if in_view(s) else Fate.OUT_OF_VIEW
        )
    return fates


def in_image(camera: PinholeCamera) -> Callable[[ObjectState], bool]:
    """Whether an object's centre projects inside ``camera``'s image."""
    size = (camera.intrinsics.width, camera.intrinsics.height)

    def inside(o: ObjectState) -> bool:
        u, v = camera.project([[o.pose.x, o.pose.y, max(o.z, 0.0)]])[0]
        return bool(0 <= u < size[0] and 0 <= v < size[1])

    return inside


def target_lifted(attempt: Attempt) -> bool:
    """The grasp lifted its target (ground truth), or held something (a real cell's view)."""
    if attempt.lifted is None:
        return attempt.success
    return attempt.target_instance is not None and attempt.target_instance in attempt.lifted


def _lifted_any(attempt: Attempt) -> bool:
    return attempt.success if attempt.lifted is None else bool(attempt.lifted)


def _removed_any(attempt: Attempt) -> bool:
    return attempt.success if attempt.removed is None else bool(attempt.removed)


def grasps(attempts: Sequence[Attempt]) -> list[Attempt]:
    """The attempts in which the gripper closed."""
    return [a for a in attempts if a.outcome.closed]


def cleared(trial: TrialRecord) -> bool:
    """Every object reached the drop zone (a real cell: perception sees none left)."""
    if trial.fates is None:
        return trial.objects_left == 0
    return all(f.removed for f in trial.fates.values())


def strictly_cleared(trial: TrialRecord) -> bool:
    """Every object was removed by a grasp that targeted it (simulation only)."""
    return trial.fates is not None and all(f == Fate.GRASPED for f in trial.fates.values())


def trial_goal(spec: ExperimentSpec, trial: TrialRecord) -> bool:
    """Whether a trial reached its goal (:data:`DEFINITIONS`, ``success_rate``)."""
    attempts = trial.attempts
    if spec.task == Task.clear:
        return cleared(trial)
    if spec.task == Task.semantic:
        return len(attempts) == spec.targets_per_trial and all(a.success for a in attempts)
    return bool(attempts) and target_lifted(attempts[-1])


def _rate(k: int, n: int) -> float:
    # Six decimals: the report rounds to 0.1 %, and rounding twice can differ from a
    # count's own rate (119/121 is 98.3 %, but 0.9835 prints as 98.4 %).
    return round(k / n, 6) if n else 0.0


def rates(rows: Sequence[TrialRecord], spec: ExperimentSpec) -> Rates:
    """The rates of :data:`DEFINITIONS` over trial records, each with its counts."""
    attempts = [a for r in rows for a in r.attempts]
    closed = grasps(attempts)
    hits = sum(target_lifted(a) for a in closed)
    done = sum(cleared(r) for r in rows) if spec.task == Task.clear else None
    known = spec.task == Task.clear and all(r.fates is not None or r.fault for r in rows)
    strict = sum(strictly_cleared(r) for r in rows) if known else None
    faults = [r.fault.split(":")[0] for r in rows if r.fault]
    # The paper's 60/60 counts named targets, found or not: a class perception never
    # finds ("nothing to grasp") is no grasp attempt, but it is a target missed.
    named = sum(a.success for a in attempts) if spec.task == Task.semantic else None
    seconds = [r.sim_seconds for r in rows if r.sim_seconds is not None]
    timed = bool(seconds) and len(seconds) == len(rows)
    picks = sum(_removed_any(a) for a in closed)
    fates = [f for r in rows for f in (r.fates or {}).values()]
    return Rates(
        n_trials=len(rows),
        success_rate=_rate(sum(r.success for r in rows), len(rows)),
        grasp_success=_rate(hits, len(closed)),
        grasps=(hits, len(closed)),
        lifted_any=_rate(sum(_lifted_any(a) for a in closed), len(closed)),
        no_grasp_rate=_rate(len(attempts) - len(closed), len(attempts)),
        no_grasps=(len(attempts) - len(closed), len(attempts)),
        remove_completion=None if done is None else _rate(done, len(rows)),
        cleared=None if done is None else (done, len(rows)),
        strict_completion=None if strict is None else _rate(strict, len(rows)),
        strictly_cleared=None if strict is None else (strict, len(rows)),
        named_success=None if named is None else _rate(named, len(attempts)),
        named_targets=None if named is None else (named, len(attempts)),
        sim_seconds=round(sum(seconds), 1) if timed else None,
        picks_per_hour=(round(3600 * picks / sum(seconds), 1) if sum(seconds) else 0.0)
        if timed
        else None,
        picks=picks if timed else None,
        phase_seconds=_phase_totals(rows) if timed else None,
        fates={f.value: fates.count(f) for f in Fate} if fates else None,
        faults={c: faults.count(c) for c in sorted(set(faults))} if faults else None,
    )


def _phase_totals(rows: Sequence[TrialRecord]) -> dict[str, float] | None:
    """The trials' seconds by phase, summed (None: a trial has no breakdown)."""
    if any(r.phase_seconds is None for r in rows):
        return None
    totals: dict[str, float] = {}
    for r in rows:
        for phase, seconds in (r.phase_seconds or {}).items():
            totals[phase] = totals.get(phase, 0.0) + seconds
    return {phase: round(seconds, 1) for phase, seconds in totals.items()}


def summarise(trials: Sequence[TrialRecord], spec: ExperimentSpec) -> Summary:
    """The headline rates over trials (overall, per background and per speed)."""
    per_background = per_speed = recovery = n_disturbed = undisturbed = None
    if len(spec.backgrounds) > 1 or len({r.background for r in trials}) > 1:
        backgrounds = dict.fromkeys(r.background for r in trials)
        per_background = {
            bg: rates([r for r in trials if r.background == bg], spec) for bg in backgrounds
        }
    if spec.speeds:
        per_speed = {
            f"{v:.2f}": rates([r for r in trials if r.speed == v], spec)
            for v in spec.speeds
            if any(r.speed == v for r in trials)
        }
    if spec.disturb_at_step is not None:
        disturbed = [r for r in trials if r.disturbed]
        calm = [r for r in trials if not r.disturbed]
        if disturbed:
            recovery = _rate(sum(r.success for r in disturbed), len(disturbed))
        n_disturbed = len(disturbed)
        undisturbed = (sum(not r.success for r in calm), len(calm))
    return Summary(
        **vars(rates(trials, spec)),
        per_background=per_background,
        per_speed=per_speed,
        recovery_rate=recovery,
        n_disturbed=n_disturbed,
        undisturbed_failures=undisturbed,
    )
