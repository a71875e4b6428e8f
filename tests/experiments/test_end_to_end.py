import json
import subprocess
import sys
from dataclasses import asdict

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from decograsp.cli import app
from decograsp.errors import CheckpointError, ConfigError
from decograsp.experiments.baseline_report import END_TO_END
from decograsp.experiments.end_to_end import (
    _build,
    compare,
    outcome,
    train_and_track,
)
from decograsp.experiments.end_to_end_state import (
    EndToEndConfig,
    checkpoint_path,
    read_checkpoint,
    restore,
    trainer_checkpoint,
)
from decograsp.experiments.report import build_report
from decograsp.policy.env import GraspEnv
from decograsp.policy.pixels import PIXELS, PixelGraspEnv
from decograsp.run_folders import load_torch, save_torch


def test_pixel_env_shows_the_scene_and_keeps_the_task() -> None:
    env = PixelGraspEnv()
    image, info = env.reset(seed=3)
    assert image.shape == (PIXELS, PIXELS, 3) and image.dtype == np.uint8
    assert env.observation_space.contains(image)
    assert info["state"].shape == (6,)
    before = image.copy()
    image, *_, info = env.step(np.array([1.0, 0.0, 0.0], np.float32))
    assert not np.array_equal(image, before)  # the arm moved in view
    assert "reward_terms" in info and info["state"].shape == (6,)
    env.close()


def test_stacked_frames_keep_the_last_images_oldest_first() -> None:
    env = PixelGraspEnv(GraspEnv(kinematic=True), size=48, frames=3)
    first, _ = env.reset(seed=3)
    assert first.shape == (48, 48, 9) and env.observation_space.contains(first)
    assert np.array_equal(first[..., :3], first[..., 6:])  # a reset repeats its image
    after, *_ = env.step(np.array([1.0, 0.0, 0.0], np.float32))
    assert np.array_equal(after[..., :3], first[..., 6:])  # shifted by one image
    assert np.array_equal(after[..., 3:6], first[..., 6:])
    assert not np.array_equal(after[..., 6:], first[..., 6:])  # the arm moved in view
    env.close()


@pytest.mark.slow
def test_pixel_training_records_an_evaluation_curve_and_cleans_up(tmp_path) -> None:
    # The tuned settings' paths: its own budget, the small CNN, stacked frames, kinematic steps.
    cfg = EndToEndConfig(
        timesteps=64,
        pixel_timesteps=512,
        eval_every=512,
        eval_episodes=1,
        pixel_network="small",
        frame_stack=2,
        image_size=48,
        kinematic=True,
    )
    curve = train_and_track("pixels", cfg, tmp_path)
    assert len(curve) == 1 and curve[0]["timesteps"] >= 512
    # An untrained agent, 40 steps of -d_t (d_t < 0.9 m) and no grasp, or one grasp's -1.
    assert -40 < curve[0]["mean_return"] < 2 and 0 <= curve[0]["grasp_attempt_rate"] <= 1
    state = json.loads((tmp_path / "end_to_end_pixels.json").read_text())
    assert state["done"] and state["curve"] == curve
    assert not checkpoint_path(tmp_path, "pixels").exists()  # the checkpoint is gone


@pytest.mark.slow
def test_an_interrupted_agent_resumes_from_its_last_evaluation(tmp_path) -> None:
    cfg = EndToEndConfig(timesteps=1024, eval_every=512, eval_episodes=1)

    def interrupt(observation, entry) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        train_and_track("poses", cfg, tmp_path, interrupt)
    state = json.loads((tmp_path / "end_to_end_poses.json").read_text())
    assert not state["done"] and len(state["curve"]) == 1
    saved = load_torch(checkpoint_path(tmp_path, "poses"))  # safetensors: never unpickled
    assert saved["state"] == state and saved["num_timesteps"] == state["timesteps"]
    assert saved["optimizer"]["param_groups"]  # Adam's state, kept beside the weights
    assert not list(tmp_path.glob("*.zip"))
    seen = []
    curve = train_and_track("poses", cfg, tmp_path, lambda obs, entry: seen.append(entry))
    assert curve[0] == state["curve"][0] and len(curve) == 2 and seen == curve[1:]
    assert curve[1]["timesteps"] >= 1024 and curve[1]["episodes"] > curve[0]["episodes"]
    with pytest.raises(ConfigError, match="other settings"):
        train_and_track("poses", EndToEndConfig(timesteps=2048, eval_every=512), tmp_path)


def test_a_resumed_trainer_gets_back_weights_adam_state_and_step_count(tmp_path) -> None:
    from stable_baselines3.common.vec_env import DummyVecEnv

    cfg = EndToEndConfig(timesteps=64, eval_every=32, eval_episodes=1)
    env = DummyVecEnv([GraspEnv])
    model = _build("poses", cfg, env)
    loss = sum(p.square().sum() for p in model.policy.parameters())
    loss.backward()
    model.policy.optimizer.step()  # Adam state to keep
    model.num_timesteps = 32
    state = {"config": asdict(cfg), "timesteps": 32, "episodes": 2, "wall_seconds": 1.0}
    path = checkpoint_path(tmp_path, "poses")
    save_torch(path, trainer_checkpoint(model, "poses", cfg, {**state, "curve": [], "done": False}))
    saved = read_checkpoint(path, "poses", cfg)
    fresh = _build("poses", EndToEndConfig(seed=5), env)
    restore(fresh, saved, path)
    assert fresh.num_timesteps == 32
    theirs = fresh.policy.state_dict()
    for name, ours in model.policy.state_dict().items():
        assert torch.equal(ours, theirs[name]), name
    want, got = model.policy.optimizer.state_dict(), fresh.policy.optimizer.state_dict()
    assert got["param_groups"] == want["param_groups"] and len(got["state"]) == len(want["state"])
    for i, moments in want["state"].items():
        for key, value in moments.items():
            assert torch.equal(got["state"][i][key], value), (i, key)
    with pytest.raises(CheckpointError, match="another agent or other settings"):
        read_checkpoint(path, "pixels", cfg)
    with pytest.raises(CheckpointError, match="another agent or other settings"):
        read_checkpoint(path, "poses", EndToEndConfig(seed=1))
    pixels = _build("pixels", cfg, DummyVecEnv([PixelGraspEnv]))
    with pytest.raises(CheckpointError, match="does not fit"):
        restore(pixels, saved, path)  # the pose agent's weights in the pixel network
    env.close()


@pytest.mark.parametrize(
    ("observation", "cfg", "message"),
    [
        ("sound", EndToEndConfig(), "observation"),
        ("pixels", EndToEndConfig(timesteps=0), "timesteps"),
        ("poses", EndToEndConfig(eval_episodes=0), "eval_episodes"),
        ("poses", EndToEndConfig(level=1.5), "level"),
        ("pixels", EndToEndConfig(pixel_network="resnet"), "pixel_network"),
        ("pixels", EndToEndConfig(frame_stack=0), "frame_stack"),
        ("pixels", EndToEndConfig(image_size=32), "image_size"),
        ("pixels", EndToEndConfig(pixel_lr=float("nan")), "pixel_lr"),
        ("pixels", EndToEndConfig(pixel_timesteps=0), "pixel_timesteps"),
        ("poses", EndToEndConfig(eval_split="train"), "eval_split"),  # type: ignore[arg-type]
        ("pixels", EndToEndConfig(pixel_episodes_ratio=0.0), "pixel_episodes_ratio"),
    ],
)
def test_bad_settings_are_refused_before_training(observation, cfg, message, tmp_path) -> None:
    with pytest.raises(ConfigError, match=message):
        train_and_track(observation, cfg, tmp_path)
    assert not any(tmp_path.iterdir())


def curve(*points: tuple[int, float]) -> list[dict]:
    return [{"episodes": e, "success_rate": s, "wall_seconds": 1.0} for e, s in points]


def test_the_ratio_is_a_lower_bound_when_pixels_never_get_there(tmp_path) -> None:
    cfg = EndToEndConfig(pixel_episodes_ratio=None)  # a step budget: the ratio is unbounded
    poses = curve((100, 0.5), (200, 0.9))
    both = outcome({"poses": poses, "pixels": curve((300, 0.2), (700, 0.85))}, cfg)
    assert both["ratio"] == 3.5 and both["ratio_lower_bound"] is None
    short = outcome({"poses": poses, "pixels": curve((300, 0.0), (900, 0.1))}, cfg)
    assert short["ratio"] is None and short["ratio_lower_bound"] == 4.5
    (tmp_path / "end_to_end.json").write_text(json.dumps(short))
    text = build_report(tmp_path).read_text()
    verdict = "the pixel agent did not reach 80 % within 4.5x the pose agent's episodes"
    assert f"| 0 | 200 | not reached | 10.0 % | - | 900 | {verdict} (900 episodes;" in text
    assert "pixels over poses: >" not in text  # the budget bounds the ratio: no more claimed
    assert (tmp_path / "end_to_end.png").stat().st_size > 1000


def test_an_episode_budget_scales_the_pose_agents_and_ends_the_curve_there(tmp_path) -> None:
    cfg = EndToEndConfig(timesteps=64, eval_every=4096, eval_episodes=1, pixel_episodes_ratio=2.5)
    assert cfg.pixel_episodes(curve((100, 0.5), (205, 0.9))) == 513  # ceil(2.5 x 205)
    assert EndToEndConfig().pixel_episodes(curve((205, 0.9))) == 2050  # the default: 10x
    steps = EndToEndConfig(pixel_timesteps=4096)  # a step budget, which overrides the ratio
    assert steps.pixel_episodes(curve((205, 0.9))) is None and steps.budget("pixels") == 4096
    assert EndToEndConfig(pixel_episodes_ratio=None).pixel_episodes(curve((205, 0.9))) is None
    with pytest.raises(ConfigError, match="never reached 80%"):
        cfg.pixel_episodes(curve((100, 0.5), (200, 0.7)))
    pixels = train_and_track("pixels", cfg, tmp_path, episodes=3)
    # Stopped and evaluated at the step the third episode ended, inside the first rollout
    # and long before eval_every; the step cap is what 3 episodes can take at most.
    assert len(pixels) == 1 and pixels[0]["episodes"] == 3
    assert pixels[0]["timesteps"] <= cfg.budget("pixels", 3) == 120


def test_the_cli_refuses_bad_settings_with_a_clear_error(tmp_path) -> None:
    result = CliRunner().invoke(
        app, ["experiments", "end-to-end", "--out", str(tmp_path), "--timesteps", "0"]
    )
    # Refused at the option (exit 2) or by EndToEndConfig.check: either names the setting.
    assert result.exit_code == 2 and "timesteps" in result.output
    assert not any(tmp_path.iterdir())


def test_training_after_rendering_does_not_crash_the_process() -> None:
    # Mesa's llvmpipe and triton (torch's, loaded with the first optimizer) both bring an
    # LLVM; triton loaded after a GL context used to segfault `experiments run --all` at
    # the baseline, after the protocols' renders. In a child process: a crash is an exit.
    code = (
        "import decograsp, torch\n"
        "from decograsp.cameras.sim import SimCamera\n"
        "from decograsp.sim.scene import SceneConfig\n"
        "from decograsp.sim.world import SimWorld\n"
        "with SimCamera(SimWorld(SceneConfig())) as camera:\n"
        "    camera.read()\n"
        "torch.optim.Adam([torch.zeros(1, requires_grad=True)])\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, timeout=300)
    assert result.returncode == 0, result.stderr.decode()[-2000:]


def test_a_finished_comparison_is_kept_not_trained_again(tmp_path) -> None:
    cfg = EndToEndConfig(timesteps=64, eval_every=32, eval_episodes=1)
    kept = {"experiment": "end-to-end", "config": asdict(cfg), "curves": {}, "ratio": 2.0}
    (tmp_path / END_TO_END).write_text(json.dumps(kept))
    assert compare(cfg, tmp_path) == kept
    assert sorted(p.name for p in tmp_path.iterdir()) == [END_TO_END]  # no agent started
