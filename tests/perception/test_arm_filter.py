"""The arm filter: detections on the robot's silhouette go, objects under the gripper stay."""

import numpy as np

from decograsp.cameras.sim import SimCamera
from decograsp.loop.build import make_detector
from decograsp.loop.config import LoopConfig
from decograsp.perception.arm_filter import ArmFilter, arm_fraction
from decograsp.perception.arm_silhouette import ArmSilhouette
from decograsp.perception.detect import detections_from_masks
from decograsp.perception.training.evaluate import evaluate
from decograsp.robots.sim_ur5 import SimUR5
from decograsp.sim import layouts
from decograsp.sim.world import SimWorld
from fakes.segmenters import DarkSegmenter


def test_arm_fraction_reads_coarse_masks_at_their_scale() -> None:
    silhouette = np.zeros((100, 100), dtype=bool)
    silhouette[:, :50] = True
    coarse = np.zeros((50, 50), dtype=bool)
    coarse[10:20, 20:30] = True  # image columns 40-59: half on the arm
    assert arm_fraction(coarse, silhouette, (2.0, 2.0)) == 0.5
    assert arm_fraction(np.zeros((50, 50), dtype=bool), silhouette, (2.0, 2.0)) == 0.0


def test_the_gripper_is_dropped_and_the_object_under_it_kept(clean_world: SimWorld) -> None:
    layout = layouts.make_layout("cluster", clean_world, np.random.default_rng(3), n_objects=5)
    layouts.apply(clean_world, layout)
    robot = SimUR5(clean_world)
    target = clean_world.objects_on_table()[0]
    robot.move_to_hover(target.pose)
    with SimCamera(clean_world) as camera:
        frame = camera.read()
        assert frame.instance_ids is not None
        twin = ArmSilhouette(camera.model)
        gripper = twin.mask(clean_world.arm_joints(), clean_world.gripper_width())
        ids = frame.instance_ids
        objects = [
            (clean_world.class_of(frame.instance_names[k]), 1.0, ids == k)
            for k in np.unique(ids[ids >= 0])
        ]
        arm_region = gripper & (np.arange(gripper.shape[0])[:, None] > gripper.shape[0] // 3)
        detections = detections_from_masks([*objects, ("eggplant", 0.6, arm_region)], camera.model)
        kept, on_arm = ArmFilter(twin).split(detections, robot.state())
    assert [d.class_name for d in on_arm] == ["eggplant"]
    assert len(kept) == len(objects)  # every object, the one under the gripper too
    partly_hidden = [arm_fraction(m, gripper, (1.0, 1.0)) for _, _, m in objects]
    assert max(partly_hidden) < 0.5


def test_the_setting_reaches_the_detector_and_the_loop_stamps_the_arm(
    clean_world: SimWorld,
) -> None:
    layouts.apply(
        clean_world, layouts.make_layout("scattered", clean_world, np.random.default_rng(1))
    )
    with SimCamera(clean_world) as camera:
        plain = make_detector(None, clean_world, camera, LoopConfig())
        filtered = make_detector(None, clean_world, camera, LoopConfig(arm_filter=True))
        assert plain.arm_filter is None and isinstance(filtered.arm_filter, ArmFilter)
        frame = camera.read()
        assert frame.arm is None  # cameras do not know the robot
        from decograsp.loop.system import GraspingSystem
        from decograsp.policy.scripted import ScriptedController

        robot = SimUR5(clean_world)
        system = GraspingSystem(camera, filtered, ScriptedController(), robot)
        stamped, arm = system.eyes.read()
        assert arm == robot.state()
        assert stamped.arm == robot.state()
        assert len(filtered.detect(stamped)) == len(plain.detect(stamped)) >= 5


def test_eval_drops_the_dark_gripper_only_with_the_arm_filter() -> None:
    seg = DarkSegmenter()
    plain = evaluate(seg, scenes=2, seed=0, layout="empty", progress=False)  # type: ignore[arg-type]
    filtered = evaluate(seg, scenes=2, seed=0, layout="empty", progress=False, arm=True)  # type: ignore[arg-type]
    assert plain["false_positives"] >= 1 and plain["arm_filter"] is False
    assert filtered["false_positives"] == 0 and filtered["arm_filter"] is True
