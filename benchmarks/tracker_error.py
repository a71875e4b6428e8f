"""How far the followed target's estimate is from the truth, on a moving target.

Dev-split moving scenes (the toy mouse on a straight, bouncing path): the loop's
detect-then-track pipeline (:func:`decograsp.loop.passes.follow`) runs on every camera
frame, Mask R-CNN passes at their own rate beside it, while the arm, started at home at the
hover height as in the loop, streams after the estimate, so that it hides the target as it
would. The world runs on by each frame's measured compute. In every frame the estimate at
the frame's time is compared with the mouse's true position then; each pass's detection
of it too, and every measurement the motion filter is given (a detection seen, a template
match), by source: the per-axis spread of those is the noise the filter is set with
(:class:`~decograsp.perception.tracking.fused.FollowSettings`). The mouse's true centre is its
body's origin; the oracle detector's (true mask, the same PCA) is reported as well, so that
the offset of a mask's centre from it is known.

Run alone on the machine: the compute time sets how far the world moves between frames.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import statistics
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import TypeVar

import numpy as np
import torch

import decograsp  # noqa: F401  (sets the GL backend before mujoco loads)
from decograsp.cameras.sim import SimCamera
from decograsp.loop.aiming import go_to_hover
from decograsp.loop.passes import SimulatedPasses, follow
from decograsp.perception.arm_silhouette import ArmSilhouette
from decograsp.perception.checkpoint import load_segmenter
from decograsp.perception.choose import largest_mask_ratio
from decograsp.perception.detect import Detector, OracleDetector, SegmenterDetector
from decograsp.perception.tracking.fused import FollowedTarget, FollowSettings
from decograsp.perception.tracking.kalman import Measurement
from decograsp.policy.action import STREAM_HORIZON
from decograsp.robots.safety import TcpVelocity
from decograsp.robots.sim_ur5 import SimUR5
from decograsp.sim import layouts
from decograsp.sim.world import SimWorld
from decograsp.splits import Split, job_seed
from decograsp.types import Detection, Frame
from report import write_section

ROOT = Path(__file__).resolve().parents[1]
T = TypeVar("T")


class FusedWitness:
    """Records each measurement a target's filter is given, as its error per axis, by source.

    The source is the call that gives it: :meth:`FollowedTarget.track` a template match,
    :meth:`FollowedTarget.update` a detection.
    """

    def __init__(self, target: FollowedTarget, truth: dict[float, tuple[float, float]]) -> None:
        self.errors: dict[str, list[tuple[float, float]]] = {"detection": [], "template": []}
        self._source = ""
        fuse = target.filter.update

        def witnessed(m: Measurement) -> bool:
            x, y = truth[m.time]
            self.errors[self._source].append((m.x - x, m.y - y))
            return fuse(m)

        def as_source(source: str, call: Callable[..., T]) -> Callable[..., T]:
            def wrapped(*args: object, **kwargs: object) -> T:
                self._source = source
                return call(*args, **kwargs)

            return wrapped

        target.filter.update = witnessed  # type: ignore[method-assign]
        target.track = as_source("template", target.track)  # type: ignore[method-assign]
        target.update = as_source("detection", target.update)  # type: ignore[method-assign]


def axis_sigma_mm(errors: list[tuple[float, float]]) -> float:
    """A robust per-axis standard deviation of ``(dx, dy)`` errors (MAD / 0.6745), mm."""
    a = np.abs(np.asarray(errors, dtype=float).ravel())
    return 1000 * float(np.median(a)) / 0.6745 if a.size else float("nan")


class Witness:
    """A detector that also records how far its detection of the target is from the truth."""

    def __init__(self, inner: Detector, truth: dict[float, tuple[float, float]]) -> None:
        self.inner, self.truth = inner, truth
        self.errors_mm: list[float] = []

    def detect(self, frame: Frame) -> list[Detection]:
        found = self.inner.detect(frame)
        x, y = self.truth[frame.timestamp]
        if found:
            nearest = min(found, key=lambda d: np.hypot(d.pose.x - x, d.pose.y - y))
            gap = 1000 * float(np.hypot(nearest.pose.x - x, nearest.pose.y - y))
            if gap < 30.0:  # the target, not another object
                self.errors_mm.append(gap)
        return found


def run_trial(
    world: SimWorld,
    camera: SimCamera,
    detector: Detector,
    seed: int,
    speed: float,
    seconds: float,
    silhouette: ArmSilhouette | None,
    settings: FollowSettings,
    fused: dict[str, list[tuple[float, float]]],
) -> tuple[list[float], list[float], bool]:
    """One scene: estimate errors (mm), detection errors (mm), and whether it was lost.

    ``fused`` gathers the filter's measurement errors, by source ("detection", "template").
    """
    robot = SimUR5(world)
    world.reset()
    layout = layouts.moving(world, np.random.default_rng(seed), speed=speed)
    layouts.apply(world, layout)
    name = layout.moving[0]
    truth: dict[float, tuple[float, float]] = {}
    witness = Witness(detector, truth)

    def read() -> Frame:
        frame = replace(camera.read(), arm=robot.state())
        p = world.object_state(name).pose
        truth[frame.timestamp] = (p.x, p.y)
        return frame

    frame = read()
    first = largest_mask_ratio(witness.detect(frame))
    if first is None:
        return [], witness.errors_mm, True
    target = FollowedTarget(first, frame.rgb, frame.timestamp, camera.model, settings=settings)
    fused_here = FusedWitness(target, truth)
    go_to_hover(robot)  # as the loop does: down to the hover height, at home
    passes = SimulatedPasses(witness)
    errors: list[float] = []
    lost = False
    t_end = world.time + seconds
    while world.time < t_end:
        t0 = time.perf_counter()
        frame = read()
        gripper = frame.arm.tcp if frame.arm else None
        pose, offloaded = follow(target, passes, frame, gripper, silhouette)
        if pose is None:
            lost = True
            break
        x, y = truth[frame.timestamp]
        errors.append(1000 * float(np.hypot(pose.x - x, pose.y - y)))
        tcp = robot.state().tcp
        vx, vy = target.velocity
        robot.stream(
            TcpVelocity(
                (pose.x - tcp.x) / STREAM_HORIZON + vx, (pose.y - tcp.y) / STREAM_HORIZON + vy
            )
        )
        world.settle(max(time.perf_counter() - t0 - offloaded, world.model.opt.timestep))
    for source, errs in fused_here.errors.items():
        fused.setdefault(source, []).extend(errs)
    return errors, witness.errors_mm, lost


def cells(v: list[float]) -> str:
    """Median and p90, or dashes for none."""
    if not v:
        return "- | -"
    return f"{statistics.median(v):.1f} | {np.percentile(v, 90):.1f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--trials", type=int, default=10)
    parser.add_argument("--speeds", type=float, nargs="+", default=[0.05, 0.08])
    parser.add_argument("--seconds", type=float, default=4.0, help="simulated s per scene")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument(
        "--beside-arm",
        action="store_true",
        help="also match the template on the pixels the arm's silhouette leaves seen",
    )
    defaults = FollowSettings()
    parser.add_argument(
        "--detection-sigma", type=float, default=defaults.views.detection_sigma, help="m, per axis"
    )
    parser.add_argument(
        "--template-sigma", type=float, default=defaults.template_sigma, help="m, per axis"
    )
    args = parser.parse_args()
    views = replace(defaults.views, detection_sigma=args.detection_sigma)
    settings = replace(defaults, views=views, template_sigma=args.template_sigma)
    torch.set_num_threads(args.threads)
    world = SimWorld()
    camera = SimCamera(world)
    sources: dict[str, Detector] = {
        "Mask R-CNN": SegmenterDetector(
            load_segmenter(ROOT / "models" / "perception"), camera.model
        ),
        "oracle masks": OracleDetector(world.class_of, camera.model),
    }
    silhouette = ArmSilhouette(camera.model)
    matching: dict[str, ArmSilhouette | None] = {"whole patch": None}
    if args.beside_arm:
        matching["beside the arm"] = silhouette
    rows = []
    with camera:
        for speed in args.speeds:
            for label, detector in sources.items():
                for how, arm in matching.items():  # side by side, on the same scenes
                    est: list[float] = []
                    det: list[float] = []
                    frames = lost = 0
                    fused: dict[str, list[tuple[float, float]]] = {}
                    for i in range(args.trials):
                        seed = job_seed(Split.dev, 0, i)
                        e, d, was_lost = run_trial(
                            world, camera, detector, seed, speed, args.seconds, arm, settings, fused
                        )
                        est += e
                        det += d
                        frames += len(e)
                        lost += was_lost
                    rows.append(
                        f"| {100 * speed:.0f} cm/s | {label} | {how} | {cells(est)} "
                        f"| {cells(det)} | {axis_sigma_mm(fused.get('detection', [])):.1f} "
                        f"({len(fused.get('detection', []))}) "
                        f"| {axis_sigma_mm(fused.get('template', [])):.1f} "
                        f"({len(fused.get('template', []))}) | {frames} | {lost}/{args.trials} |"
                    )
                    print(rows[-1], flush=True)
    write_section(
        "tracker_error",
        "\n".join(
            [
                "## Tracking error on a moving target (`tracker_error`)",
                "",
                f"{args.trials} dev-split moving scenes per speed (the toy mouse, straight "
                f"bouncing path), {args.seconds:.0f} simulated s each; the arm streams after "
                "the estimate at hover height. Every camera frame: the followed estimate "
                "(template + motion filter, detection passes beside the loop) against the "
                "true position at the frame's time; every pass: its detection of the target; "
                "every measurement given to the filter: its error per axis, as a robust "
                "standard deviation (median |error| / 0.6745; in brackets, how many), by "
                "source. The filter was set with "
                f"{1000 * settings.views.detection_sigma:.1f} mm a detection and "
                f"{1000 * settings.template_sigma:.1f} mm a template match. "
                + (
                    "The template is matched on the pixels the arm's silhouette leaves seen, "
                    "or on the whole patch, one after the other on the same scenes. "
                    if args.beside_arm
                    else ""
                )
                + f"Torch with {args.threads} threads; the world runs on by each frame's "
                "measured compute.",
                "",
                "| speed | detections | template matched | estimate error median mm | p90 mm "
                "| detection error median mm | p90 mm | detections to the filter σ mm | "
                "template matches to the filter σ mm | frames | lost |",
                "|---|---|---|---|---|---|---|---|---|---|---|",
                *rows,
            ]
        ),
    )


if __name__ == "__main__":
    main()
