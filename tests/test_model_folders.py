"""REFERENCE.md's models row, for both stages: a missing, truncated, wrong-architecture or
tampered checkpoint gives one clear CheckpointError and nothing half-loaded.

"Tampered" has two forms: an edit by hand (the manifest no longer matches its own hash),
and a folder resealed by someone running this code (every hash matches); the loaders then
still refuse what would misbehave at run time: non-finite weights, malformed config
fields. Training checkpoints and the end-to-end baseline's are never unpickled.
"""

import json
import pickle
import shutil
import zipfile
from base64 import b64encode
from pathlib import Path

import numpy as np
import pytest
import torch
from safetensors.torch import load_file, save_file

from decograsp.errors import CheckpointError
from decograsp.objects.catalog import ObjectSet, class_names
from decograsp.perception.checkpoint import (
    CONFIG,
    SEGMENTER,
    WEIGHTS,
    load_segmenter,
    save_segmenter,
)
from decograsp.perception.segmenter import build_model
from decograsp.perception.segmenter_config import _FIELD_RULES, SegmenterConfig, preset
from decograsp.policy import checkpoint as policy_checkpoint
from decograsp.policy.checkpoint import POLICY, load_policy, save_policy
from decograsp.policy.network import PaperPolicy
from decograsp.run_folders import load_torch, save_torch
from decograsp.storage import MANIFEST_HASH, ModelFolder, seal, sha256_file

CLASSES = class_names(ObjectSet.world)


@pytest.fixture(scope="module")
def segmenter(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("segmenter")
    config = preset("lite", CLASSES)
    torch.manual_seed(0)
    return save_segmenter(build_model(config), config, folder)


@pytest.fixture(scope="module")
def policy(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("policy")
    obs, act = policy_checkpoint._spaces()
    torch.manual_seed(0)
    return save_policy(PaperPolicy(obs, act, lr_schedule=lambda _: 0.0), folder)


def copy(folder: Path, tmp_path: Path) -> Path:
    return Path(shutil.copytree(folder, tmp_path / folder.name))


def edit_config(folder: Path, change) -> None:
    """Edit config.json by hand (its own hash left as it was)."""
    manifest = json.loads((folder / CONFIG).read_text())
    change(manifest)
    (folder / CONFIG).write_text(json.dumps(manifest, indent=2))


def reseal(folder: Path, stage: ModelFolder, change=lambda m: None) -> None:
    """Edit config.json and recompute every hash, as someone running this code could."""
    manifest = json.loads((folder / stage.manifest).read_text())
    change(manifest)
    manifest["sha256"] = sha256_file(folder / stage.weights)
    (folder / stage.manifest).write_text(json.dumps(seal(manifest)))


# -- the segmenter ---------------------------------------------------------------------


def test_segmenter_missing_folder_or_weights_is_refused(segmenter, tmp_path) -> None:
    with pytest.raises(CheckpointError, match="not found"):
        load_segmenter(tmp_path / "absent")
    folder = copy(segmenter, tmp_path)
    (folder / WEIGHTS).unlink()
    with pytest.raises(CheckpointError, match=r"weights\.safetensors not found"):
        load_segmenter(folder)


def test_segmenter_truncated_weights_are_refused(segmenter, tmp_path) -> None:
    folder = copy(segmenter, tmp_path)
    data = (folder / WEIGHTS).read_bytes()
    (folder / WEIGHTS).write_bytes(data[: len(data) // 3])
    with pytest.raises(CheckpointError, match=r"sha256.*\(truncated or modified\)"):
        load_segmenter(folder)
    reseal(folder, SEGMENTER)  # a matching hash does not make a truncated file readable
    with pytest.raises(CheckpointError, match="cannot read"):
        load_segmenter(folder)


def test_segmenter_truncated_config_is_refused(segmenter, tmp_path) -> None:
    folder = copy(segmenter, tmp_path)
    text = (folder / CONFIG).read_text()
    (folder / CONFIG).write_text(text[: len(text) // 2])
    with pytest.raises(CheckpointError, match="not valid JSON"):
        load_segmenter(folder)


def test_segmenter_wrong_architecture_is_refused(segmenter, tmp_path) -> None:
    folder = copy(segmenter, tmp_path)
    reseal(folder, SEGMENTER, lambda m: m["segmenter"].update(box_head_dim=128))
    with pytest.raises(CheckpointError, match=r"does not fit \(wrong shape: roi_heads"):
        load_segmenter(folder)
    state = load_file(segmenter / WEIGHTS)
    state.pop("backbone.body.conv1.weight")
    save_file(state, folder / WEIGHTS)
    reseal(folder, SEGMENTER, lambda m: m["segmenter"].update(box_head_dim=256))
    with pytest.raises(CheckpointError, match=r"missing: backbone\.body\.conv1\.weight"):
        load_segmenter(folder)


def test_segmenter_tampered_class_names_are_refused(segmenter, tmp_path) -> None:
    # Two names swapped keep every tensor shape: only the manifest's own hash sees it.
    folder = copy(segmenter, tmp_path)
    classes = list(CLASSES)
    classes[0], classes[1] = classes[1], classes[0]
    edit_config(folder, lambda m: m["segmenter"].update(classes=classes))
    with pytest.raises(CheckpointError, match=r"config\.json was edited after it was written"):
        load_segmenter(folder)


def test_segmenter_tampered_metrics_are_refused(segmenter, tmp_path) -> None:
    folder = copy(segmenter, tmp_path)
    edit_config(folder, lambda m: m.update(metrics={"white_scattered": {"mask_ap50": 1.0}}))
    with pytest.raises(CheckpointError, match="edited after it was written"):
        load_segmenter(folder)


def test_segmenter_from_an_older_format_is_refused_with_what_to_do(segmenter, tmp_path) -> None:
    folder = copy(segmenter, tmp_path)
    edit_config(folder, lambda m: m.pop(MANIFEST_HASH))
    with pytest.raises(CheckpointError, match=r"ship the model again.*or retrain"):
        load_segmenter(folder)


def test_segmenter_nan_weights_with_matching_hashes_are_refused(segmenter, tmp_path) -> None:
    folder = copy(segmenter, tmp_path)
    state = load_file(folder / WEIGHTS)
    state["roi_heads.box_predictor.cls_score.weight"][0, 0] = float("nan")
    save_file(state, folder / WEIGHTS)
    reseal(folder, SEGMENTER)
    with pytest.raises(CheckpointError, match=r"non-finite weights.*cls_score\.weight"):
        load_segmenter(folder)


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (lambda m: m.update(segmenter=[]), "must be a JSON object"),
        (lambda m: m["segmenter"].update(image_size="big"), "'image_size'"),
        (lambda m: m["segmenter"].update(image_size=True), "'image_size'"),
        (lambda m: m["segmenter"].update(image_size=10**9), "'image_size'"),
        (lambda m: m["segmenter"].pop("classes"), "missing keys: classes"),
        (lambda m: m["segmenter"].update(classes=[1, 2]), "'classes'"),
        (lambda m: m["segmenter"].update(classes=[]), "'classes'"),
        (lambda m: m["segmenter"].update(classes=["apple", "apple"]), "'classes'"),
        (lambda m: m["segmenter"].update(backbone="vgg"), "'backbone'"),
        (lambda m: m["segmenter"].update(anchor_sizes=[16, 32]), "4 anchor sizes"),
        (lambda m: m["segmenter"].update(aspect_ratios=[1.0, -2.0]), "'aspect_ratios'"),
        (lambda m: m["segmenter"].update(score_threshold=float("nan")), "'score_threshold'"),
        # torch's own check (GroupNorm groups), raised while building: still one line
        (lambda m: m["segmenter"].update(mask_head_layers=[66] * 4), "divisible"),
        (lambda m: m["segmenter"].update(extra=1), "unknown keys: extra"),
    ],
)
def test_segmenter_malformed_config_fields_are_named(segmenter, tmp_path, change, field) -> None:
    folder = copy(segmenter, tmp_path)
    reseal(folder, SEGMENTER, change)
    with pytest.raises(CheckpointError) as refused:
        load_segmenter(folder)
    message = str(refused.value)
    assert f"{folder / CONFIG}: bad segmenter config" in message and field in message
    assert "\n" not in message


def test_every_segmenter_config_field_is_checked() -> None:
    assert set(_FIELD_RULES) == set(SegmenterConfig.__dataclass_fields__)


def test_the_shipped_segmenter_is_in_the_sealed_format() -> None:
    seg = load_segmenter("models/perception", classes=CLASSES)
    assert seg.config.classes == CLASSES


# -- the policy ------------------------------------------------------------------------


def test_policy_missing_folder_or_weights_is_refused(policy, tmp_path) -> None:
    with pytest.raises(CheckpointError, match="not found"):
        load_policy(tmp_path / "absent")
    folder = copy(policy, tmp_path)
    (folder / POLICY.weights).unlink()
    with pytest.raises(CheckpointError, match=r"policy\.safetensors not found"):
        load_policy(folder)


def test_policy_truncated_weights_are_refused(policy, tmp_path) -> None:
    folder = copy(policy, tmp_path)
    data = (folder / POLICY.weights).read_bytes()
    (folder / POLICY.weights).write_bytes(data[:200])
    with pytest.raises(CheckpointError, match="truncated or modified"):
        load_policy(folder)
    reseal(folder, POLICY)
    with pytest.raises(CheckpointError, match="does not fit the policy network"):
        load_policy(folder)


def test_policy_wrong_architecture_is_refused(policy, tmp_path) -> None:
    folder = copy(policy, tmp_path)
    state = load_file(folder / POLICY.weights)
    key = next(k for k in state if k.endswith("weight"))
    state[key] = torch.zeros(3, 3)
    save_file(state, folder / POLICY.weights)
    reseal(folder, POLICY)
    with pytest.raises(CheckpointError, match="does not fit the policy network"):
        load_policy(folder)


def test_policy_tampered_config_is_refused(policy, tmp_path) -> None:
    folder = copy(policy, tmp_path)
    edit_config(folder, lambda m: m.update(metrics={"policy_world": {"success_rate": 1.0}}))
    with pytest.raises(CheckpointError, match="edited after it was written"):
        load_policy(folder)
    reseal(folder, POLICY, lambda m: m.update(env_id="other/Env-v0"))
    with pytest.raises(CheckpointError, match="field 'env_id' must be"):
        load_policy(folder)


def test_policy_nan_weights_with_matching_hashes_are_refused(policy, tmp_path) -> None:
    folder = copy(policy, tmp_path)
    state = load_file(folder / POLICY.weights)
    key = sorted(state)[0]
    state[key].view(-1)[0] = float("inf")
    save_file(state, folder / POLICY.weights)
    reseal(folder, POLICY)
    with pytest.raises(CheckpointError, match=r"non-finite weights \(NaN or inf in"):
        load_policy(folder)


def test_the_shipped_policy_is_in_the_sealed_format() -> None:
    loaded = load_policy("models/policy")
    action, _ = loaded.predict(np.zeros(6, np.float32))
    assert action.shape == (3,) and np.isfinite(action).all()


# -- training checkpoints: never unpickled ---------------------------------------------


class Payload:
    """Unpickling this creates a marker file: proof that a loader ran a pickle's code."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (open, (str(self.marker), "w"))


def test_trainer_checkpoints_round_trip_optimizer_state_without_pickle(tmp_path) -> None:
    net = torch.nn.Linear(3, 2)
    optim = torch.optim.AdamW(net.parameters(), lr=0.01)
    net(torch.ones(1, 3)).sum().backward()
    optim.step()
    state = net.state_dict()
    state["alias"] = state["weight"]  # shared memory, as SB3's shared trunk has
    save_torch(tmp_path / "c.pt", {"model": state, "optimizer": optim.state_dict(), "n": 3})
    back = load_torch(tmp_path / "c.pt")
    assert back["n"] == 3 and torch.equal(back["model"]["alias"], net.weight.detach())
    again = torch.optim.AdamW(net.parameters(), lr=0.01)
    again.load_state_dict(back["optimizer"])
    assert again.state_dict()["param_groups"] == optim.state_dict()["param_groups"]
    for key, value in optim.state_dict()["state"][0].items():
        assert torch.equal(again.state_dict()["state"][0][key], value)
    assert (tmp_path / "c.pt").read_bytes()[8:9] == b"{"  # a safetensors header, no pickle


def test_a_pickled_training_checkpoint_is_refused_not_unpickled(tmp_path) -> None:
    marker = tmp_path / "ran"
    torch.save({"model": Payload(marker)}, tmp_path / "checkpoint.pt")
    with pytest.raises(CheckpointError, match="never unpickled"):
        load_torch(tmp_path / "checkpoint.pt")
    assert not marker.exists()
    torch.load(tmp_path / "checkpoint.pt", weights_only=False)  # the control: it would run
    assert marker.exists()


# -- the end-to-end baseline: a planted zip is refused, never loaded --------------------


def planted_sb3_zip(path: Path, marker: Path) -> Path:
    """An SB3-style zip whose ``data`` holds a cloudpickled entry, as SB3's save writes."""
    payload = b64encode(pickle.dumps(Payload(marker))).decode()
    data = {"policy_class": {":type:": "<class 'type'>", ":serialized:": payload}}
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("data", json.dumps(data))
        z.writestr("_stable_baselines3_version", "2.9.0")
    return path


def test_a_planted_sb3_zip_in_the_run_folder_is_refused_not_loaded(tmp_path) -> None:
    from typer.testing import CliRunner

    from decograsp.cli import app
    from decograsp.experiments.end_to_end import compare, train_and_track
    from decograsp.experiments.end_to_end_state import EndToEndConfig

    marker = tmp_path / "ran"
    out = tmp_path / "out"
    out.mkdir()
    planted_sb3_zip(out / "end_to_end_pixels.zip", marker)
    cfg = EndToEndConfig(timesteps=64, eval_every=64, eval_episodes=1)
    with pytest.raises(CheckpointError, match=r"end_to_end_pixels\.zip is an SB3 zip.*never loads"):
        train_and_track("pixels", cfg, out)
    with pytest.raises(CheckpointError, match="SB3 zip"):
        compare(cfg, out)  # refused before the poses agent trains
    result = CliRunner().invoke(app, ["experiments", "end-to-end", "--out", str(out)])
    assert result.exit_code == 2 and "SB3 zip" in result.output
    assert len(result.output.strip().splitlines()) == 1
    assert not marker.exists()
    assert sorted(p.name for p in out.iterdir()) == ["end_to_end_pixels.zip"]  # nothing else
    from stable_baselines3 import PPO

    with pytest.raises(Exception):  # noqa: B017 (the control: SB3 runs the payload)
        PPO.load(out / "end_to_end_pixels.zip")
    assert marker.exists()


def test_a_pickle_in_place_of_the_end_to_end_checkpoint_is_refused(tmp_path) -> None:
    from decograsp.experiments.end_to_end import train_and_track
    from decograsp.experiments.end_to_end_state import EndToEndConfig, checkpoint_path

    marker = tmp_path / "ran"
    cfg = EndToEndConfig(timesteps=64, eval_every=64, eval_episodes=1)
    checkpoint_path(tmp_path, "poses").write_bytes(pickle.dumps(Payload(marker)))
    with pytest.raises(CheckpointError, match="not a decograsp checkpoint"):
        train_and_track("poses", cfg, tmp_path)
    assert not marker.exists()
