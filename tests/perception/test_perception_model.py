import json
import shutil

import numpy as np
import pytest
import torch
from safetensors.torch import load_file, save_file
from typer.testing import CliRunner

from decograsp.cli import app
from decograsp.errors import CheckpointError, ConfigError
from decograsp.objects.catalog import ObjectSet, class_names
from decograsp.perception.checkpoint import CONFIG, WEIGHTS, load_segmenter, save_segmenter
from decograsp.perception.data.synthetic import generate
from decograsp.perception.segmenter import build_model
from decograsp.perception.segmenter_config import preset
from decograsp.perception.training.train import TrainConfig, train
from decograsp.splits import job_seed
from decograsp.storage import seal

runner = CliRunner()


@pytest.fixture(scope="module")
def tiny_data(tmp_path_factory):
    root = tmp_path_factory.mktemp("data")
    generate(root, 4, seed=11, width=160, height=160, progress=False)
    return root


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory):
    folder = tmp_path_factory.mktemp("model")
    config = preset("lite", class_names(ObjectSet.world))
    torch.manual_seed(0)
    save_segmenter(build_model(config), config, folder)
    return folder


def test_lite_and_paper_presets_build_without_downloads() -> None:
    lite = build_model(preset("lite", ("a", "b")))
    n = sum(p.numel() for p in lite.parameters())
    assert 3e6 < n < 6.25e6  # float32 weights under 25 MB
    assert any(isinstance(m, torch.nn.GroupNorm) for m in lite.backbone.body.modules())
    paper = preset("paper", ("a",))
    assert paper.image_size == 600 and paper.backbone == "resnet50_fpn"
    with pytest.raises(ConfigError):
        preset("huge", ("a",))


def test_training_smoke_run_through_the_cli_changes_the_weights(tiny_data, tmp_path) -> None:
    run = tmp_path / "run"
    result = runner.invoke(
        app,
        [
            "perception",
            "train",
            "--data",
            str(tiny_data),
            "--out",
            str(run),
            "--iterations",
            "2",
            "--batch-size",
            "2",
        ],
    )
    assert result.exit_code == 0, result.output
    trained = load_file(run / "model" / WEIGHTS)
    torch.manual_seed(0)  # the same init as the run
    init = build_model(preset("lite", class_names(ObjectSet.world))).state_dict()
    changed = [k for k in trained if not torch.equal(trained[k], init[k])]
    assert len(changed) > len(trained) // 2
    manifest = json.loads((run / "model" / CONFIG).read_text())
    assert manifest["training"]["iterations_done"] == 2
    # A second run in the same folder must be an explicit resume.
    again = runner.invoke(
        app,
        ["perception", "train", "--data", str(tiny_data), "--out", str(run), "--iterations", "2"],
    )
    assert again.exit_code == 2 and "--resume" in again.output


@pytest.mark.slow
def test_resume_reproduces_an_uninterrupted_run(tiny_data, tmp_path) -> None:
    cfg = TrainConfig(data=str(tiny_data), iterations=3, batch_size=1, checkpoint_every=1)
    train(cfg, tmp_path / "full", progress=False)
    short = TrainConfig(data=str(tiny_data), iterations=2, batch_size=1, checkpoint_every=1)
    train(short, tmp_path / "cut", progress=False)
    train(cfg, tmp_path / "cut", resume=True, progress=False)
    a = load_file(tmp_path / "full" / "model" / WEIGHTS)
    b = load_file(tmp_path / "cut" / "model" / WEIGHTS)
    assert all(torch.allclose(a[k], b[k], atol=1e-6) for k in a)


def test_nan_loss_steps_are_skipped_and_the_last_good_model_kept(
    tiny_data, tmp_path, monkeypatch
) -> None:
    from torchvision.models.detection import MaskRCNN

    real_forward = MaskRCNN.forward
    calls = {"n": 0}

    def flaky(self, images, targets=None):
        out = real_forward(self, images, targets)
        calls["n"] += 1
        if self.training and calls["n"] == 2:
            out = {k: v * float("nan") for k, v in out.items()}
        return out

    monkeypatch.setattr(MaskRCNN, "forward", flaky)
    cfg = TrainConfig(data=str(tiny_data), iterations=3, batch_size=1)
    result = train(cfg, tmp_path / "run", progress=False)
    assert result.bad_steps == 1 and result.stopped_by == "done"
    state = load_file(tmp_path / "run" / "model" / WEIGHTS)
    assert all(torch.isfinite(v).all() for v in state.values())


def test_segmenter_predicts_instances_at_input_resolution(tiny_model) -> None:
    seg = load_segmenter(tiny_model)
    seg.score_threshold = 0.0
    rgb = np.random.default_rng(0).integers(0, 255, (240, 200, 3), dtype=np.uint8)
    found = seg.predict(rgb)
    assert all(
        p.mask.shape == (240, 200) and p.class_name in class_names(ObjectSet.world) for p in found
    )
    with pytest.raises(ConfigError):
        seg.predict(rgb[..., 0])


def test_missing_truncated_tampered_or_mismatched_models_are_refused(tiny_model, tmp_path) -> None:
    with pytest.raises(CheckpointError, match="not found"):
        load_segmenter(tmp_path / "nothing")
    truncated = tmp_path / "truncated"
    shutil.copytree(tiny_model, truncated)
    data = (truncated / WEIGHTS).read_bytes()
    (truncated / WEIGHTS).write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError, match="sha256"):
        load_segmenter(truncated)
    wrong = tmp_path / "wrong"
    shutil.copytree(tiny_model, wrong)
    state = load_file(wrong / WEIGHTS)
    state.pop(next(iter(state)))
    save_file(state, wrong / WEIGHTS)
    manifest = json.loads((wrong / CONFIG).read_text())
    import hashlib

    manifest["sha256"] = hashlib.sha256((wrong / WEIGHTS).read_bytes()).hexdigest()
    (wrong / CONFIG).write_text(json.dumps(manifest))
    with pytest.raises(CheckpointError, match="edited after it was written"):
        load_segmenter(wrong)  # a hash edited by hand: the manifest's own hash sees it
    (wrong / CONFIG).write_text(json.dumps(seal(manifest)))
    with pytest.raises(CheckpointError, match="missing"):
        load_segmenter(wrong)  # resealed: every hash matches, the architecture does not
    with pytest.raises(CheckpointError, match="trained on classes"):
        load_segmenter(tiny_model, classes=("apple",))
    bad_json = tmp_path / "badjson"
    shutil.copytree(tiny_model, bad_json)
    (bad_json / CONFIG).write_text("{not json")
    with pytest.raises(CheckpointError, match="not valid JSON"):
        load_segmenter(bad_json)


def test_show_and_eval_commands_run_on_a_model(tiny_model, tmp_path) -> None:
    from PIL import Image

    img = tmp_path / "in.png"
    Image.fromarray(np.full((120, 120, 3), 200, np.uint8)).save(img)
    out = tmp_path / "fig.png"
    result = runner.invoke(
        app,
        ["perception", "show", "--image", str(img), "--out", str(out), "--model", str(tiny_model)],
    )
    assert result.exit_code == 0, result.output
    assert Image.open(out).size == (120, 120)
    bad = runner.invoke(
        app,
        [
            "perception",
            "show",
            "--image",
            str(tmp_path / "nope.png"),
            "--out",
            str(out),
            "--model",
            str(tiny_model),
        ],
    )
    assert bad.exit_code == 2 and "cannot read" in bad.output and "nope.png" in bad.output
    report = tmp_path / "eval.json"
    args = ["perception", "eval", "--model", str(tiny_model), "--scenes", "1", "--json"]
    result = runner.invoke(app, [*args, str(report), "--split", "test", "--seed", "7"])
    assert result.exit_code == 0, result.output
    data = json.loads(report.read_text())
    assert data["split"] == "test" and data["scene_seeds"] == [job_seed("test", 7, 0)] * 2
    # The card of a shipped model is rewritten from test evaluations only.
    shipped = tmp_path / "shipped"
    shutil.copytree(tiny_model, shipped)
    card = runner.invoke(
        app, ["perception", "card", "--model", str(shipped), "--eval", str(report)]
    )
    assert card.exit_code == 0, card.output
    text = (shipped / "MODEL_CARD.md").read_text()
    assert "(test split)" in text and f"| {job_seed('test', 7, 0)}-" in text
    dev = tmp_path / "dev.json"
    dev.write_text(json.dumps({**data, "split": "dev"}))
    refused = runner.invoke(
        app, ["perception", "card", "--model", str(shipped), "--eval", str(dev)]
    )
    assert refused.exit_code == 2 and "dev split" in refused.output
    # ... and from evaluations of its own weights only (the report names them).
    assert data["weights_sha256"] == json.loads((shipped / CONFIG).read_text())["sha256"]
    other = tmp_path / "other.json"
    other.write_text(json.dumps({**data, "weights_sha256": "0" * 64}))
    refused = runner.invoke(
        app, ["perception", "card", "--model", str(shipped), "--eval", str(other)]
    )
    assert refused.exit_code == 2 and "scored weights 000000000000" in refused.output
    for key in (
        "mask_ap",
        "mask_ap50",
        "per_class_ap50",
        "center_err_mm_median",
        "angle_err_deg_median",
        "class_accuracy",
        "infer_ms_median",
        "n_images",
    ):
        assert key in data
    assert data["n_images"] == 1


def test_init_weights_copy_what_fits_from_a_local_checkpoint(tmp_path) -> None:
    from decograsp.perception.segmenter import load_init_weights

    config = preset("lite", ("a", "b"))
    torch.manual_seed(1)
    donor = build_model(config)
    # A torchvision-style checkpoint of another head size: the trunk fits, the heads don't.
    state = {k: v for k, v in donor.state_dict().items() if k.startswith("backbone.")}
    state["roi_heads.box_predictor.cls_score.weight"] = torch.zeros(99, 256)
    path = tmp_path / "local.pth"
    torch.save({"model": state}, path)
    torch.manual_seed(2)
    model = build_model(config)
    copied, skipped = load_init_weights(model, path)
    assert copied == len(state) - 1 and skipped == 1
    key = "backbone.body.conv1.weight"
    assert torch.equal(model.state_dict()[key], donor.state_dict()[key])
    shipped_style = tmp_path / "weights.safetensors"
    save_file({k: v.contiguous() for k, v in donor.state_dict().items()}, shipped_style)
    torch.manual_seed(3)
    again = build_model(config)
    copied, skipped = load_init_weights(again, shipped_style)
    assert copied == len(donor.state_dict()) and skipped == 0
    with pytest.raises(CheckpointError, match="not found"):
        load_init_weights(model, tmp_path / "absent.pth")
    (tmp_path / "junk.pth").write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="cannot read"):
        load_init_weights(model, tmp_path / "junk.pth")


@pytest.mark.parametrize("workers", ["1", "2"])
def test_eval_filters_reach_the_report_serially_and_on_workers(
    tiny_model, tmp_path, workers: str
) -> None:
    report = tmp_path / "eval.json"
    args = ["perception", "eval", "--model", str(tiny_model), "--scenes", "2", "--layout"]
    flags = ["--arm-filter", "--workers", workers, "--json", str(report)]
    result = runner.invoke(app, [*args, "empty", *flags])
    assert result.exit_code == 0, result.output
    data = json.loads(report.read_text())
    assert data["arm_filter"] is True and data["depth_filter"] is False
    result = runner.invoke(
        app, [*args, "empty", "--depth", "--workers", workers, "--json", str(report)]
    )
    assert result.exit_code == 0, result.output
    data = json.loads(report.read_text())
    assert data["arm_filter"] is False and data["depth_filter"] is True
