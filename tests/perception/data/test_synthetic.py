import json
import subprocess
import sys
import time

import numpy as np
import pytest
from typer.testing import CliRunner

from decograsp.cli import app
from decograsp.errors import ConfigError, JobsFailed
from decograsp.jobs.executor import Backend, BackendKind
from decograsp.objects.catalog import ObjectSet, class_names
from decograsp.perception.data.coco import decode_mask, load_dataset
from decograsp.perception.data.synthetic import PARTS, generate
from decograsp.sim.randomize import is_test_colour

SIZE = 160


def test_generated_dataset_is_valid_coco_with_world_classes(tmp_path) -> None:
    generate(tmp_path, 4, seed=3, width=SIZE, height=SIZE, progress=False)
    ds = load_dataset(tmp_path)
    assert ds.classes == class_names(ObjectSet.world) and len(ds.classes) == 21
    assert len(ds.images) == 4
    anns = [a for v in ds.annotations.values() for a in v]
    assert anns
    for a in anns:
        mask = decode_mask(a["segmentation"])
        assert mask.shape == (SIZE, SIZE)
        assert mask.sum() == a["area"] > 0
        x, y, w, h = a["bbox"]
        vs, us = np.nonzero(mask)
        assert (x, y, x + w - 1, y + h - 1) == (us.min(), vs.min(), us.max(), vs.max())
        assert 1 <= a["category_id"] <= 21
    ids = [a["id"] for a in anns]
    assert len(set(ids)) == len(ids)


def test_test_backgrounds_are_kept_out_of_the_randomisation(tmp_path) -> None:
    generate(tmp_path, 6, seed=4, width=SIZE, height=SIZE, progress=False)
    for part in sorted((tmp_path / PARTS).glob("*.json")):
        rgb = np.array(json.loads(part.read_text())["drawn"]["table_rgb"])
        assert not is_test_colour(rgb, 0.2)


def test_generation_killed_midway_resumes_to_identical_bytes(tmp_path) -> None:
    ref, cut = tmp_path / "ref", tmp_path / "cut"
    generate(ref, 6, seed=7, width=SIZE, height=SIZE, progress=False)
    code = (
        f"from decograsp.perception.data.synthetic import generate; "
        f"generate({str(cut)!r}, 6, 7, {SIZE}, {SIZE}, progress=False)"
    )
    proc = subprocess.Popen([sys.executable, "-c", code])
    deadline = time.time() + 60
    while time.time() < deadline and len(list((cut / PARTS).glob("*.json"))) < 2:
        time.sleep(0.02)
    proc.kill()
    proc.wait()
    assert not (cut / "annotations.json").exists()
    # Nothing half-written: no temp files survive as data.
    assert all(
        not p.name.endswith(".png") or p.stat().st_size > 0 for p in (cut / "images").iterdir()
    )
    generate(cut, 6, seed=7, width=SIZE, height=SIZE, progress=False)
    for name in ["annotations.json", *[f"images/{i:06d}.png" for i in range(6)]]:
        assert (cut / name).read_bytes() == (ref / name).read_bytes(), name


def test_a_folder_made_with_other_settings_is_refused(tmp_path) -> None:
    generate(tmp_path, 2, seed=1, width=SIZE, height=SIZE, progress=False)
    with pytest.raises(ConfigError, match="other settings"):
        generate(tmp_path, 2, seed=2, width=SIZE, height=SIZE, progress=False)
    with pytest.raises(ConfigError):
        generate(tmp_path / "new", 0, seed=1)


def _same_dataset(a, b, images: int) -> None:
    for name in ["annotations.json", *[f"images/{i:06d}.png" for i in range(images)]]:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


@pytest.mark.slow
def test_workers_and_ray_write_the_serial_bytes(tmp_path, local_ray) -> None:
    ref = tmp_path / "serial"
    generate(ref, 5, seed=11, width=SIZE, height=SIZE, progress=False)
    for name, backend in (
        ("local", Backend(workers=2, threads=1)),
        ("ray", Backend(BackendKind.ray, workers=2, threads=1)),
    ):
        generate(tmp_path / name, 5, 11, SIZE, SIZE, progress=False, backend=backend)
        _same_dataset(ref, tmp_path / name, 5)


def test_a_failing_image_is_reported_the_others_kept_and_a_rerun_completes(tmp_path) -> None:
    out, ref = tmp_path / "ds", tmp_path / "ref"
    generate(ref, 4, seed=5, width=SIZE, height=SIZE, progress=False)
    (out / "images" / "000001.png").mkdir(parents=True)  # image 1 cannot be written
    two = Backend(workers=2, threads=1)
    with pytest.raises(JobsFailed, match=r"1 of 4 images failed \(image 1: IsADirectoryError"):
        generate(out, 4, 5, SIZE, SIZE, progress=False, backend=two)
    assert not (out / "annotations.json").exists()
    assert sorted(p.name for p in (out / PARTS).iterdir()) == [
        "000000.json",
        "000002.json",
        "000003.json",
    ]
    (out / "images" / "000001.png").rmdir()
    generate(out, 4, 5, SIZE, SIZE, progress=False, backend=two)  # only image 1 is left
    _same_dataset(out, ref, 4)


def test_the_command_exits_1_and_counts_the_failed_images(tmp_path) -> None:
    out = tmp_path / "ds"
    (out / "images" / "000000.png").mkdir(parents=True)
    command = ["data", "generate", "--out", str(out), "--images", "2", "--width", "96"]
    result = CliRunner().invoke(app, [*command, "--height", "96", "--workers", "2"])
    assert result.exit_code == 1 and "Traceback" not in result.output
    assert "error: 1 of 2 images failed (image 0: IsADirectoryError" in result.output
    assert (out / PARTS / "000001.json").is_file()
