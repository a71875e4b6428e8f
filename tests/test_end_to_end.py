import numpy as np
import pytest

from decograsp.experiments.end_to_end import train_and_track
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


def test_end_to_end_training_records_an_evaluation_curve(tmp_path) -> None:
    out = tmp_path / "curve.json"
    records = train_and_track("pixels", 512, seed=0, eval_every=512, eval_episodes=1, out=out)
    assert len(records) == 1 and records[0]["timesteps"] >= 512 and out.is_file()
    with pytest.raises(ValueError, match="observation"):
        train_and_track("sound", 1, 0, 1, 1)
