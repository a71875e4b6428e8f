import json
import subprocess
import sys
from dataclasses import asdict

import numpy as np
import pytest
from typer.testing import CliRunner

from decograsp.cli import app
from decograsp.errors import ConfigError
from decograsp.experiments.end_to_end import EndToEndConfig, compare, outcome, train_and_track
from decograsp.experiments.report import END_TO_END, build_report
from decograsp.policy.pixels import PIXELS, PixelGraspEnv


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


@pytest.mark.slow
def test_pixel_training_records_an_evaluation_curve_and_cleans_up(tmp_path) -> None:
    cfg = EndToEndConfig(timesteps=512, eval_every=512, eval_episodes=1)
    curve = train_and_track("pixels", cfg, tmp_path)
    assert len(curve) == 1 and curve[0]["timesteps"] >= 512
    state = json.loads((tmp_path / "end_to_end_pixels.json").read_text())
    assert state["done"] and state["curve"] == curve
    assert not (tmp_path / "end_to_end_pixels.zip").exists()  # the checkpoint is gone


@pytest.mark.slow
def test_an_interrupted_agent_resumes_from_its_last_evaluation(tmp_path) -> None:
    cfg = EndToEndConfig(timesteps=1024, eval_every=512, eval_episodes=1)

    def interrupt(observation, entry) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        train_and_track("poses", cfg, tmp_path, interrupt)
    state = json.loads((tmp_path / "end_to_end_poses.json").read_text())
    assert not state["done"] and len(state["curve"]) == 1
    assert (tmp_path / "end_to_end_poses.zip").is_file()
    seen = []
    curve = train_and_track("poses", cfg, tmp_path, lambda obs, entry: seen.append(entry))
    assert curve[0] == state["curve"][0] and len(curve) == 2 and seen == curve[1:]
    assert curve[1]["timesteps"] >= 1024 and curve[1]["episodes"] > curve[0]["episodes"]
    with pytest.raises(ConfigError, match="other settings"):
        train_and_track("poses", EndToEndConfig(timesteps=2048, eval_every=512), tmp_path)


@pytest.mark.parametrize(
    ("observation", "cfg", "message"),
    [
        ("sound", EndToEndConfig(), "observation"),
        ("pixels", EndToEndConfig(timesteps=0), "timesteps"),
        ("poses", EndToEndConfig(eval_episodes=0), "eval_episodes"),
        ("poses", EndToEndConfig(level=1.5), "level"),
    ],
)
def test_bad_settings_are_refused_before_training(observation, cfg, message, tmp_path) -> None:
    with pytest.raises(ConfigError, match=message):
        train_and_track(observation, cfg, tmp_path)
    assert not any(tmp_path.iterdir())


def curve(*points: tuple[int, float]) -> list[dict]:
    return [{"episodes": e, "success_rate": s, "wall_seconds": 1.0} for e, s in points]


def test_the_ratio_is_a_lower_bound_when_pixels_never_get_there(tmp_path) -> None:
    cfg = EndToEndConfig()
    poses = curve((100, 0.5), (200, 0.9))
    both = outcome({"poses": poses, "pixels": curve((300, 0.2), (700, 0.85))}, cfg)
    assert both["ratio"] == 3.5 and both["ratio_lower_bound"] is None
    short = outcome({"poses": poses, "pixels": curve((300, 0.0), (900, 0.1))}, cfg)
    assert short["ratio"] is None and short["ratio_lower_bound"] == 4.5
    (tmp_path / "end_to_end.json").write_text(json.dumps(short))
    text = build_report(tmp_path).read_text()
    assert "| pixels | not reached | 10.0 % | 10.0 % | 900 |" in text
    assert "pixels over poses: **> 4.5x (lower bound" in text
    assert (tmp_path / "end_to_end.png").stat().st_size > 1000


def test_the_cli_refuses_bad_settings_with_a_clear_error(tmp_path) -> None:
    result = CliRunner().invoke(
        app, ["experiments", "end-to-end", "--out", str(tmp_path), "--timesteps", "0"]
    )
    assert result.exit_code != 0 and "timesteps must be at least 1" in result.output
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
