"""Bad inputs to the data, calibration and image commands: one line, exit code 2, nothing made.

Each case builds its inputs in a fresh folder, runs the command line in-process and checks
that stderr is exactly one ``error: ...`` line naming the problem, that there is no
traceback, and that the files the command would write are not there (or are unchanged).
"""

import json
import struct
import zlib
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

from decograsp.cli import app
from decograsp.objects.catalog import ObjectSet, class_names
from decograsp.perception.data.coco import annotation, write_dataset
from decograsp.perception.data.generator_settings import GeneratorSettings

runner = CliRunner()
K = {"width": 64, "height": 64, "fx": 50.0, "fy": 50.0, "cx": 32.0, "cy": 32.0}


def bomb(path: Path) -> Path:
    """A PNG whose header claims 20000 x 20000 pixels (400 megapixels)."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        crc = struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
        return struct.pack(">I", len(data)) + kind + data + crc

    header = chunk(b"IHDR", struct.pack(">IIBBBBB", 20000, 20000, 8, 0, 0, 0, 0))
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n"
        + header
        + chunk(b"IDAT", zlib.compress(b"\0" * 100))
        + chunk(b"IEND", b"")
    )
    return path


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def coco_with_a_text_file(root: Path) -> Path:
    """A dataset of two images, the second a text file named .png."""
    (root / "images").mkdir(parents=True)
    Image.fromarray(np.zeros((64, 64, 3), np.uint8)).save(root / "images" / "a.png")
    (root / "images" / "b.png").write_text("not an image")
    mask = np.zeros((64, 64), dtype=bool)
    mask[10:30, 10:30] = True
    images = [
        {"id": i, "file_name": f"images/{n}.png", "width": 64, "height": 64}
        for i, n in ((1, "a"), (2, "b"))
    ]
    write_dataset(root, ("cup",), images, [annotation(1, 1, 1, mask), annotation(2, 2, 1, mask)])
    return root


def generator_folder(root: Path, part: str | None = None, settings: str | None = None) -> Path:
    """A ``data generate`` folder of one 64x64 image, its files as given."""
    ok = GeneratorSettings(1, 0, 64, 64, class_names(ObjectSet.world)).as_json()
    write(root / "generator.json", json.dumps(ok) if settings is None else settings)
    if part is not None:
        write(root / "images" / "000000.png", "")
        write(root / "parts" / "000000.json", part)
    return root


def labelme_all_bad(src: Path) -> Path:
    doc = {"shapes": [], "imageHeight": 10, "imageWidth": 10, "imageData": None}
    write(src / "long.json", json.dumps({**doc, "imagePath": "x" * 300}))
    write(src / "passwd.json", json.dumps({**doc, "imagePath": "/etc/passwd"}))
    return src


GEN = ["data", "generate", "--images", "1", "--width", "64", "--height", "64"]

# name: (set up in tmp -> arguments, words the line must hold, paths that must not appear)
CASES: dict[str, tuple[Callable[[Path], list[str]], str, list[str]]] = {
    "calibrate a 400-megapixel photo": (
        lambda t: [
            "calibrate",
            "--image",
            str(bomb(t / "b.png")),
            "--intrinsics",
            str(write(t / "k.json", json.dumps(K))),
            "--out",
            str(t / "c.json"),
        ],
        "over the 50 megapixels",
        ["c.json"],
    ),
    "perception show a 400-megapixel photo": (
        lambda t: [
            "perception",
            "show",
            "--image",
            str(bomb(t / "b.png")),
            "--out",
            str(t / "s.png"),
        ],
        "over the 50 megapixels",
        ["s.png"],
    ),
    "an unknown ArUco dictionary": (
        lambda t: [
            "calibrate",
            "--sim",
            "--out",
            str(t / "c.json"),
            "--board",
            str(write(t / "board.json", '{"dictionary": "DICT_FOO"}')),
        ],
        "unknown ArUco dictionary 'DICT_FOO': one of DICT_4X4_50",
        ["c.json"],
    ),
    "an unknown ArUco dictionary for the print": (
        lambda t: [
            "calibrate",
            "--print-board",
            str(t / "p.png"),
            "--board",
            str(write(t / "board.json", '{"dictionary": "DICT_FOO"}')),
        ],
        "unknown ArUco dictionary",
        ["p.png"],
    ),
    "intrinsics that are not an object": (
        lambda t: [
            "calibrate",
            "--image",
            str(t / "x.png"),
            "--intrinsics",
            str(write(t / "k.json", "[1, 2]")),
            "--out",
            str(t / "c.json"),
        ],
        "--intrinsics file",
        ["c.json"],
    ),
    "a calibration written under a file": (
        lambda t: ["calibrate", "--sim", "--out", str(write(t / "afile", "") / "c.json")],
        "afile is a file",
        [],
    ),
    "a COCO file_name that is not an image": (
        lambda t: [
            "perception",
            "train",
            "--data",
            str(coco_with_a_text_file(t / "ds")),
            "--out",
            str(t / "run"),
            "--iterations",
            "1",
            "--batch-size",
            "1",
        ],
        "1 of 2 images of the dataset",
        ["run/train_config.json", "run/tb"],  # no run started: no --resume needed
    ),
    "a truncated generator.json": (
        lambda t: [*GEN, "--out", str(generator_folder(t / "g", settings='{"images": 1, "se'))],
        "generator.json is damaged",
        ["g/images", "g/parts"],
    ),
    "a generator.json holding a list": (
        lambda t: [*GEN, "--out", str(generator_folder(t / "g", settings="[]"))],
        "holds a JSON list",
        ["g/images", "g/parts"],
    ),
    "a truncated part file": (
        lambda t: [*GEN, "--out", str(generator_folder(t / "g", part='{"image": {"id"'))],
        "part file",
        ["g/annotations.json"],
    ),
    "a part file of another image": (
        lambda t: [*GEN, "--out", str(generator_folder(t / "g", part='{"image": {"id": 4}}'))],
        "not image 0's record",
        ["g/annotations.json"],
    ),
    "a dataset under a file": (
        lambda t: [*GEN, "--out", str(write(t / "afile", "") / "g")],
        "afile is a file",
        [],
    ),
    "a LabelMe folder with nothing usable": (
        lambda t: [
            "data",
            "import-labelme",
            str(labelme_all_bad(t / "lm")),
            "--classes",
            str(write(t / "classes.txt", "cup\n")),
            "--out",
            str(t / "ds"),
        ],
        "no LabelMe file",
        ["ds/images", "ds/annotations.json", "ds/.import-partial"],
    ),
}


@pytest.mark.parametrize("name", list(CASES))
def test_bad_input_gives_one_line_exit_2_and_nothing_half_written(tmp_path, name) -> None:
    setup, words, absent = CASES[name]
    args = setup(tmp_path)
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    result = runner.invoke(app, args)
    lines = result.stderr.splitlines()
    assert result.exit_code == 2, result.output
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert words in lines[0]
    assert "Traceback" not in result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)
    for rel in absent:
        assert not (tmp_path / rel).exists(), rel
    for path, data in before.items():  # inputs, and earlier runs' files, untouched
        assert path.read_bytes() == data, path


@pytest.mark.parametrize(
    "option, value", [("--width", "5"), ("--height", "5000"), ("--seed", "-1")]
)
def test_a_nonsense_size_or_seed_is_refused_before_anything_is_written(
    tmp_path, option, value
) -> None:
    """Refused as the options are parsed (a usage error: exit 2) or by the library."""
    out = tmp_path / "g"
    result = runner.invoke(app, [*GEN, option, value, "--out", str(out)])
    assert result.exit_code == 2 and option in result.output
    assert "Traceback" not in result.output
    assert not out.exists()  # so --width 64 then works, not "width differ"


def test_an_import_with_bad_files_skips_them_and_reports(tmp_path) -> None:
    src = labelme_all_bad(tmp_path / "lm")
    image = tmp_path / "lm" / "good.png"
    Image.fromarray(np.zeros((10, 10, 3), np.uint8)).save(image)
    doc = {"shapes": [], "imageHeight": 10, "imageWidth": 10, "imageData": None}
    write(src / "good.json", json.dumps({**doc, "imagePath": "good.png"}))
    classes = write(tmp_path / "classes.txt", "cup\n")
    args = ["data", "import-labelme", str(src), "--classes", str(classes)]
    result = runner.invoke(app, [*args, "--out", str(tmp_path / "ds")])
    assert result.exit_code == 0, result.output
    assert "1 images, 0 instances; 2 files skipped" in result.stdout
    report = json.loads((tmp_path / "ds" / "import_report.json").read_text())
    reasons = {s["file"]: s["reason"] for s in report["skipped"]}
    assert "outside the LabelMe folder" in reasons["passwd.json"]
    assert "cannot be used" in reasons["long.json"]


def test_the_image_count_option_has_the_generators_bound(tmp_path) -> None:
    from decograsp.cli import data
    from decograsp.perception.data import generator_settings

    assert data.MAX_IMAGES == generator_settings.MAX_IMAGES
    args = ["data", "generate", "--out", str(tmp_path / "g")]
    result = runner.invoke(app, [*args, "--images", str(data.MAX_IMAGES + 1)])
    assert result.exit_code == 2 and "Invalid value for '--images'" in result.output
    assert not (tmp_path / "g").exists()
