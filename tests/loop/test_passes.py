"""Detection passes at their own rate, the target followed in every frame between them."""

import time

import numpy as np

from decograsp.cameras.sim import SimCamera
from decograsp.loop.clock import SimulatedClock
from decograsp.loop.config import AttemptLimits, LoopConfig
from decograsp.loop.passes import SimulatedPasses, ThreadedPasses
from decograsp.loop.system import GraspingSystem
from decograsp.perception.arm_silhouette import ArmSilhouette
from decograsp.perception.detect import OracleDetector
from decograsp.perception.tracking.base import TrackerKind
from decograsp.perception.tracking.fused import FollowedTarget
from decograsp.policy.scripted import ScriptedController
from decograsp.robots.sim_ur5 import SimUR5
from decograsp.sim import layouts
from decograsp.types import Frame

PASS_S = 0.15  # a Mask R-CNN pass on 2 cores


class SlowDetector(OracleDetector):
    """Ground-truth masks that take a Mask R-CNN's time."""

    seconds = PASS_S

    def detect(self, frame: Frame):
        time.sleep(self.seconds)
        return super().detect(frame)


class SlowerDetector(SlowDetector):
    """A pass well over any streamed step's time (a frame's render and the follow)."""

    seconds = 0.4


def streamed(
    world, speed: float, controller=None, detector=SlowDetector, beside_arm=False, **settings
):
    """A mouse at ``speed`` and the streamed loop with passes, on a simulated clock."""
    layout = layouts.moving(world, np.random.default_rng(1), speed=speed)
    layouts.apply(world, layout)
    limits = {k: settings.pop(k) for k in list(settings) if k in ("max_steps", "max_track_s")}
    camera = SimCamera(world)
    detect = detector(world.class_of, camera.model)
    passes = SimulatedPasses(detect)
    system = GraspingSystem(
        camera,
        detect,
        controller or ScriptedController(),
        SimUR5(world),
        # 80 ms of compute a step, whatever this machine's speed: outcomes do not vary
        clock=SimulatedClock(world.settle, latency=0.08),
        # streamed: steps as short as the compute
        config=LoopConfig(tracker=TrackerKind.template, **settings),
        limits=AttemptLimits(**limits),
        passes=passes,
        silhouette=ArmSilhouette(camera.model) if beside_arm else None,
    )
    return layout, camera, system, passes


def test_between_passes_the_loop_follows_its_target_and_grasps_it(clean_world) -> None:
    layout, camera, system, passes = streamed(clean_world, 0.0, detector=SlowerDetector)
    with camera:
        attempt = system.grasp()
    assert attempt.success and attempt.held == layout.moving[0]
    # Fewer passes than control steps: between them the loop ran on the template.
    assert 0 < len(passes.seconds) < attempt.steps
    # The loop's own perception never waited for a pass (they run beside it).
    assert max(system.times.perception) < PASS_S


def test_a_pass_is_released_at_its_frames_time_plus_its_compute(clean_world) -> None:
    camera = SimCamera(clean_world)
    passes = SimulatedPasses(SlowDetector(clean_world.class_of, camera.model))
    with camera:
        frame = camera.read()
    spent = passes.start(frame)
    assert spent >= PASS_S and not passes.idle
    assert passes.start(frame) == 0.0 and len(passes.seconds) == 1  # one at a time
    assert passes.finished(frame.timestamp + 0.5 * spent) is None
    done = passes.finished(frame.timestamp + spent)
    assert done is not None and done.frame is frame and passes.idle


def test_a_real_cells_pass_runs_on_its_own_thread(clean_world) -> None:
    camera = SimCamera(clean_world)
    passes = ThreadedPasses(SlowDetector(clean_world.class_of, camera.model))
    with camera:
        frame = camera.read()
    t0 = time.perf_counter()
    assert passes.start(frame) == 0.0 and time.perf_counter() - t0 < PASS_S  # not waited for
    assert passes.finished(0.0) is None
    deadline = time.monotonic() + 10
    while (done := passes.finished(0.0)) is None and time.monotonic() < deadline:
        time.sleep(0.01)
    passes.close()
    assert done is not None and done.seconds >= PASS_S and passes.idle


def test_the_template_tracker_follows_the_target_with_a_template(clean_world) -> None:
    layout = layouts.moving(clean_world, np.random.default_rng(2), speed=0.0)
    layouts.apply(clean_world, layout)
    camera = SimCamera(clean_world)
    detector = OracleDetector(clean_world.class_of, camera.model)
    system = GraspingSystem(
        camera,
        detector,
        ScriptedController(),
        SimUR5(clean_world),
        config=LoopConfig(tracker=TrackerKind.template),
        passes=SimulatedPasses(detector),
    )
    with camera:
        seen, frame = system.eyes.look_once()
    target = system._track(seen[0], frame, 0)
    assert isinstance(target.tracker, FollowedTarget) and target.tracker.template is not None


def test_streamed_steps_run_at_camera_rate_and_catch_a_moving_target(clean_world) -> None:
    layout, camera, system, _ = streamed(clean_world, 0.05, beside_arm=True)
    step_times: list[float] = []
    system.on_step = lambda: step_times.append(clean_world.time)
    with camera:
        attempt = system.grasp()
    assert attempt.success and attempt.held == layout.moving[0]
    # No step waits for a move to end: each lasts the loop's own compute (a blocking
    # 3 cm step at the UR5's accelerations takes about 0.85 s).
    assert float(np.median(np.diff(step_times))) < 0.3


class Circling:
    """A controller that never lets the trigger fire: full speed in a circle."""

    def __init__(self) -> None:
        self.k = 0

    def predict(self, observation, deterministic: bool = True):
        self.k += 1
        return np.array([np.cos(self.k / 5), np.sin(self.k / 5), 0.0]), None


def test_a_streamed_attempt_gives_up_after_its_seconds_of_frames(clean_world) -> None:
    _, camera, system, _ = streamed(
        clean_world, 0.0, Circling(), OracleDetector, max_track_s=1.5, max_steps=3
    )
    frames: list[float] = []
    system.on_step = lambda: frames.append(clean_world.time)
    with camera:
        attempt = system.grasp()
    assert attempt.outcome == "step limit"
    assert attempt.steps > 3  # the step count is not the streamed loop's budget
    # The budget counts from the choosing frame: its look (80 ms) and the move to the
    # hover height are spent before the first step.
    assert 0.4 < frames[-1] - frames[0] < 1.5 - 0.08


def test_each_step_records_how_old_its_detection_is(clean_world) -> None:
    """Between passes a step rests on the last pass's frame: older than the pass took."""
    _, camera, system, _ = streamed(clean_world, 0.0, detector=SlowerDetector)
    with camera:
        system.grasp()
    times = system.times
    assert len(times.age) == len(times.policy) > 0
    assert min(times.age) >= 0.0
    assert max(times.age) >= SlowerDetector.seconds  # a pass's frame, used once released


def test_passes_on_the_loops_own_cores_are_charged_to_its_steps(clean_world) -> None:
    _, camera, system, passes = streamed(clean_world, 0.0, inline_passes=True)
    with camera:
        system.grasp()
    assert len(passes.seconds) > 0
    assert max(system.times.perception) >= PASS_S  # the step that ran a pass waited for it


def test_the_choosing_look_advances_the_simulated_clock_before_the_arm_moves(clean_world) -> None:
    """The world runs on for the first look's measured compute, as a real cell's does."""
    layout = layouts.moving(clean_world, np.random.default_rng(1), speed=0.05)
    layouts.apply(clean_world, layout)
    camera = SimCamera(clean_world)
    waits: list[tuple[float, float]] = []  # (world time when asked, seconds)

    def wait(seconds: float) -> None:
        waits.append((clean_world.time, seconds))
        clean_world.settle(seconds)

    t0 = clean_world.time
    system = GraspingSystem(
        camera,
        SlowDetector(clean_world.class_of, camera.model),
        ScriptedController(),
        SimUR5(clean_world),
        clock=SimulatedClock(wait),
        limits=AttemptLimits(max_steps=2),
    )
    with camera:
        system.grasp()
    first_time, first_seconds = waits[0]
    assert first_time == t0  # before the arm's move to the hover height
    assert first_seconds >= PASS_S  # the look's measured time, detection included
