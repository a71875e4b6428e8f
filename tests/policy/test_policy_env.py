import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from decograsp.geometry import wrap_half_turn
from decograsp.policy import ENV_ID
from decograsp.policy.action import EPSILON, MAX_STEP_XY, TRIGGER_STEPS
from decograsp.policy.env import CENTRING, JAW_LEVER, MAX_STEPS, PROGRESS, GraspEnv
from decograsp.policy.observation import POSITION_SCALE, build_observation
from decograsp.policy.scripted import ScriptedController
from decograsp.types import ObjectPose


@pytest.fixture(scope="module")
def env() -> GraspEnv:
    return GraspEnv()


def test_env_passes_gymnasium_and_sb3_checkers() -> None:
    env = gym.make(ENV_ID)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    sb3_check_env(env.unwrapped)
    env.close()


def test_same_seed_same_episode(env: GraspEnv) -> None:
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (6, 3)).astype(np.float32)
    runs = []
    for _ in range(2):
        obs, info = env.reset(seed=42)
        trace = [obs.tobytes(), info["object_class"]]
        for a in actions:
            obs, r, term, trunc, _ = env.step(a)
            trace += [obs.tobytes(), r, term, trunc]
        runs.append(trace)
    assert runs[0] == runs[1]
    other, _ = env.reset(seed=43)
    assert other.tobytes() != runs[0][0]


def test_reward_terms_match_the_paper(env: GraspEnv) -> None:
    obs, info = env.reset(seed=5)
    d0 = info["distance"]
    toward = ScriptedController().predict(obs)[0] * 0.5
    _, r, _, _, info = env.step(toward)
    d1 = info["distance"]
    assert d1 < d0
    assert info["reward_terms"] == {
        "distance": -d1,
        "progress": 0.1,
        "grasp": 0.0,
        "centring": 0.0,
    }
    assert r == pytest.approx(-d1 + 0.1)
    _, r, _, _, info = env.step(-toward)
    d2 = info["distance"]
    assert d2 > d1
    assert r == pytest.approx(-d2 - 0.1)
    # d_t is the planar distance plus the jaw term of the yaw error.
    obj = env.world.object_state(env._target).pose
    tcp = env.robot.state().tcp
    position = math.hypot(obj.x - tcp.x, obj.y - tcp.y)
    yaw = abs(wrap_half_turn(obj.theta - tcp.theta))
    assert info["position_error"] == pytest.approx(position)
    assert info["yaw_error"] == pytest.approx(yaw)
    assert d2 == pytest.approx(position + JAW_LEVER * yaw)


def test_turning_the_jaws_counts_only_through_the_jaw_term(env: GraspEnv) -> None:
    obs, info = env.reset(seed=11)
    turn = np.array([0.0, 0.0, np.sign(ScriptedController().predict(obs)[0][2])], np.float32)
    assert info["yaw_error"] > math.radians(20)  # this seed starts far from aligned
    _, _, _, _, info = env.step(turn)
    assert info["reward_terms"]["progress"] == 0.1  # aligning the jaws is approaching
    literal = GraspEnv(jaw_lever=0.0)
    literal.reset(seed=11)
    _, r, _, _, info = literal.step(turn)
    assert abs(info["distance"] - info["position_error"]) < 1e-12
    assert info["reward_terms"]["progress"] == 0.0 and r == pytest.approx(-info["distance"])
    with pytest.raises(ValueError, match="jaw_lever"):
        GraspEnv(jaw_lever=-1.0)


def test_the_centred_reward_pays_by_the_metre_and_for_where_the_jaws_close() -> None:
    env = GraspEnv(reward="centred")
    obs, info = env.reset(seed=5)
    d0 = info["distance"]
    toward = ScriptedController().predict(obs)[0] * 0.5
    _, r, _, _, info = env.step(toward)
    d1 = info["distance"]
    assert info["reward_terms"]["progress"] == pytest.approx(PROGRESS * (d0 - d1))
    assert r == pytest.approx(-d1 + PROGRESS * (d0 - d1))
    _, r, _, _, info = env.step(-toward)  # moving away costs what approaching earned
    assert info["reward_terms"]["progress"] == pytest.approx(-PROGRESS * (info["distance"] - d1))
    ctrl = ScriptedController()
    obs, _ = env.reset(seed=8)
    while True:
        obs, r, term, trunc, info = env.step(ctrl.predict(obs)[0])
        if term or trunc:
            break
    assert info["success"] and info["reward_terms"]["grasp"] == 1.0
    assert info["reward_terms"]["centring"] == pytest.approx(-CENTRING * info["distance"])
    assert r == pytest.approx(1.0 - CENTRING * info["distance"])
    # Fired far off: a failed grasp, and the centring term at its bound.
    env.reset(seed=9)
    for _ in range(2):
        _, r, term, _, info = env.step(np.zeros(3, np.float32))
    assert term and info["distance"] > 1 / CENTRING and not info["success"]
    assert info["reward_terms"]["centring"] == -1.0 and r == -2.0
    with pytest.raises(ValueError, match="reward"):
        GraspEnv(reward="sparse")


def test_grasp_trigger_fires_after_k_small_actions(env: GraspEnv) -> None:
    obs, _ = env.reset(seed=8)
    ctrl = ScriptedController()
    steps = 0
    while True:
        action = ctrl.predict(obs)[0]
        obs, r, term, trunc, info = env.step(action)
        steps += 1
        if np.linalg.norm(action) >= EPSILON:
            assert not info["grasp_triggered"]
        if term or trunc:
            break
    assert info["grasp_triggered"] and info["success"] and r == 1.0
    assert info["reward_terms"]["grasp"] == 1.0
    # Small actions far from the object: the trigger fires and the grasp fails.
    obs, info = env.reset(seed=9)
    tiny = np.full(3, 0.5 * EPSILON / math.sqrt(3), dtype=np.float32)
    for k in range(TRIGGER_STEPS):
        obs, r, term, _, info = env.step(tiny)
        assert term == (k == TRIGGER_STEPS - 1)
    if info["position_error"] > 0.12:
        assert not info["success"] and r == -1.0


def test_bad_actions_are_rejected_and_leave_the_state_untouched(env: GraspEnv) -> None:
    env.reset(seed=1)
    before = env.world.data.qpos.copy()
    for bad in ([np.nan, 0, 0], [0, np.inf, 0], [0, 0, -np.inf]):
        with pytest.raises(ValueError, match="finite"):
            env.step(np.array(bad, dtype=np.float32))
    for shape in ((2,), (3, 1), (4,)):
        with pytest.raises(ValueError, match="shape"):
            env.step(np.zeros(shape, dtype=np.float32))
    np.testing.assert_array_equal(env.world.data.qpos, before)


def test_huge_actions_are_clipped_and_flagged(env: GraspEnv) -> None:
    env.reset(seed=2)
    start = env.robot.state().tcp
    _, _, _, _, info = env.step(np.array([1e6, -1e6, 1e6], dtype=np.float32))
    assert info["action_clipped"]
    end = env.robot.state().tcp
    moved = math.hypot(end.x - start.x, end.y - start.y)
    assert moved <= MAX_STEP_XY * math.sqrt(2) + 2e-3


def test_divergence_ends_the_episode_with_a_flag_and_reset_recovers(env: GraspEnv) -> None:
    env.reset(seed=3)
    dof = env.world.object_dof[env._target]
    env.world.data.qvel[dof : dof + 3] = 1e12
    obs, _, term, _, info = env.step(np.zeros(3, dtype=np.float32))
    assert term and info["sim_unstable"] and np.all(np.isfinite(obs))
    obs, _ = env.reset(seed=3)
    obs, _r, term, _trunc, info = env.step(np.zeros(3, dtype=np.float32))
    assert not info["sim_unstable"] and np.all(np.isfinite(obs))


def test_episode_truncates_at_the_step_limit(env: GraspEnv) -> None:
    env.reset(seed=4)
    away = np.array([1.0, 0.0, 0.0], dtype=np.float32)
    for k in range(MAX_STEPS):
        _, _, term, trunc, _ = env.step(away if k % 2 == 0 else -away)
        assert not term
    assert trunc


def test_observation_builder_normalises_and_rejects_nan() -> None:
    obs = build_observation(ObjectPose(0.15, -0.3, math.pi / 4), ObjectPose(0.0, 0.3, -0.5))
    np.testing.assert_allclose(
        obs, [0.15 / POSITION_SCALE, -1.0, 0.5, 0.0, 1.0, -0.5 / (math.pi / 2)], rtol=1e-6
    )
    assert obs.dtype == np.float32
    with pytest.raises(ValueError, match="non-finite"):
        build_observation(ObjectPose(math.nan, 0, 0), ObjectPose(0, 0, 0))


def test_the_jaws_angle_is_the_representative_nearest_the_objects() -> None:
    """theta - theta_r is the jaws' yaw error the short way round, and it turns smoothly."""
    target = ObjectPose(0.0, 0.0, math.radians(80))
    errors = []
    for jaws in range(-100, 101, 5):  # the jaws turning through -90 deg (= +90 deg)
        obs = build_observation(target, ObjectPose(0.0, 0.0, math.radians(jaws)))
        errors.append(math.degrees((obs[2] - obs[5]) * math.pi / 2))
        assert errors[-1] == pytest.approx(math.degrees(wrap_half_turn(math.radians(80 - jaws))))
    # -100 deg is 80 deg the jaws' way round: aligned. The error then changes by the 5 deg
    # of each step, passing through the jaws' own wrap at -90 deg; it jumps only once,
    # where it is 90 deg and either way round is as short.
    assert errors[0] == pytest.approx(0.0, abs=1e-4)
    steps = np.diff(errors)
    jumps = np.flatnonzero(np.abs(steps + 5) > 1e-3)
    assert len(jumps) == 1 and abs(steps[jumps[0]]) == pytest.approx(175, abs=1e-3)
    assert abs(errors[jumps[0]]) == pytest.approx(90, abs=1e-3)


def test_a_moving_episode_slides_the_object_and_carries_each_step_along() -> None:
    """Turning the jaws to and fro (no planar action, no trigger), the TCP keeps pace."""
    env = GraspEnv(moving=0.1)
    env.reset(seed=7)
    assert math.hypot(*env.world.driven_velocity()) > 0.05  # this seed draws a fast one
    tracks = []
    for k in range(5):
        _, _, terminated, _, _ = env.step(np.array([0.0, 0.0, 0.3 * (-1) ** k], np.float32))
        assert not terminated
        obj, tcp = env._object_pose(), env.robot.state().tcp
        tracks.append((obj.x, obj.y, tcp.x, tcp.y))
    (ox0, oy0, tx0, ty0), (ox1, oy1, tx1, ty1) = tracks[1], tracks[-1]
    slid = math.hypot(ox1 - ox0, oy1 - oy0)
    assert slid > 0.01
    # Carried by the last step's duration, the TCP moved as the object did.
    lag = math.hypot((tx1 - tx0) - (ox1 - ox0), (ty1 - ty0) - (oy1 - oy0))
    assert lag < 0.25 * slid
    env.close()


def test_the_scripted_controller_grasps_moving_objects_with_the_tracked_descent() -> None:
    env = GraspEnv(moving=0.1)
    controller = ScriptedController()
    successes = []
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        done = False
        while not done:
            obs, _, term, trunc, info = env.step(controller.predict(obs)[0])
            done = term or trunc
        successes.append(info["success"])
    assert all(successes)
    env.close()


def test_moving_speeds_outside_the_drive_s_range_are_refused() -> None:
    for bad in (-0.01, math.nan, 10.0):
        with pytest.raises(ValueError, match="moving must be a speed"):
            GraspEnv(moving=bad)


def test_kinematic_approach_steps_agree_with_physics_on_the_same_episodes() -> None:
    """The shortcut of training's approach: same steps, outcome and trigger offset."""
    from decograsp.policy.action import ControllerKind
    from decograsp.policy.checkpoint import load_controller
    from decograsp.policy.evaluate import evaluate
    from decograsp.storage import SHIPPED_POLICY

    policy = load_controller(ControllerKind.policy, SHIPPED_POLICY)
    physical, kinematic = (
        evaluate(policy, 4, 3, env=GraspEnv(kinematic=k), progress=False)["episodes"]
        for k in (False, True)
    )
    for a, b in zip(physical, kinematic, strict=True):
        assert (a["steps"], a["success"]) == (b["steps"], b["success"])
        assert b["trigger_offset_mm"] == pytest.approx(a["trigger_offset_mm"], abs=1.0)
    with pytest.raises(ValueError, match="still objects"):
        GraspEnv(kinematic=True, moving=0.05)


def test_a_kinematic_step_takes_no_simulated_time_but_reports_its_duration() -> None:
    env = GraspEnv(kinematic=True)
    env.reset(seed=2)
    before, tcp = env.world.time, env.robot.state().tcp
    report = env.robot.move_by(0.02, 0.0, 0.0)
    assert env.world.time == before and report.duration > 0.03  # 2 cm at 0.5 m/s
    assert env.robot.state().tcp.x == pytest.approx(tcp.x + 0.02, abs=1e-3)
