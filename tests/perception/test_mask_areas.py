"""Full-mask areas M from the catalog's geometry and the camera, for any camera."""

import json
import math

import numpy as np
import pytest

from builders import SHIPPED_PERCEPTION
from decograsp.cameras.model import PinholeCamera
from decograsp.cameras.sim import SimCamera
from decograsp.errors import CalibrationError, ConfigError
from decograsp.objects.catalog import CATALOG
from decograsp.objects.reference_areas import full_mask_area
from decograsp.perception.checkpoint import load_segmenter
from decograsp.perception.data.reference_areas import OUT_OF_VIEW_Q
from decograsp.perception.detect import OracleDetector, SegmenterDetector
from decograsp.perception.mask_areas import areas_for, areas_path, load_areas, save_areas
from decograsp.sim.scene import SceneConfig
from decograsp.sim.world import Placement, SimWorld
from decograsp.types import Frame

MODEL = SHIPPED_PERCEPTION


def _raised(camera: PinholeCamera, dz: float) -> PinholeCamera:
    T = camera.T_table_camera.copy()
    T[2, 3] += dz
    return PinholeCamera(camera.intrinsics, T)


def _render_alone(world: SimWorld, name: str, camera: SimCamera) -> int:
    world.reset(OUT_OF_VIEW_Q)
    world.place([Placement(name, 0.0, 0.0, 0.0)])
    world.settle(0.3)
    frame = camera.read()
    return int((frame.instance_ids == world.object_names.index(name)).sum())


def test_the_geometry_gives_the_rendered_areas_of_every_class(world: SimWorld) -> None:
    with SimCamera(world) as cam:
        areas = areas_for(cam.model)
    assert (areas.width, areas.height) == (600, 600)
    for name in CATALOG:  # the renders stored at 600 x 600 (test_mask_area keeps them fresh)
        assert areas.of(name) == pytest.approx(full_mask_area(name), rel=0.01), name


def _sharp(camera: PinholeCamera, factor: int) -> PinholeCamera:
    """The same lens with ``factor`` times the pixels along each axis."""
    k = camera.intrinsics
    sharp = type(k)(
        k.width * factor,
        k.height * factor,
        k.fx * factor,
        k.fy * factor,
        (k.cx + 0.5) * factor - 0.5,
        (k.cy + 0.5) * factor - 0.5,
    )
    return PinholeCamera(sharp, camera.T_table_camera)


def test_a_higher_camera_sees_smaller_masks_as_the_pinhole_model_says() -> None:
    world = SimWorld(SceneConfig(roster=("pudding_box", "yogurt_cup", "sponge", "corn")))
    with SimCamera(world) as cam:
        near = cam.model
        # Flat tops: the top face is the silhouette, and its area goes as 1 / distance^2
        # (4x the pixels per axis, so that counting whole pixels costs < 0.5 %).
        low, high = areas_for(_sharp(near, 4)), areas_for(_sharp(_raised(near, 0.5), 4))
        for name in ("pudding_box", "yogurt_cup", "sponge"):
            top = CATALOG[name].bounds()[2]
            expected = ((1.0 - top) / (1.5 - top)) ** 2
            assert high.of(name) / low.of(name) == pytest.approx(expected, rel=0.005), name
        # And the geometry at 1.5 m is what the simulator renders there, for any shape.
        far = areas_for(_raised(near, 0.5))
        world.model.cam_pos[cam.cam_id][2] += 0.5
        for name in ("pudding_box", "yogurt_cup", "corn"):
            assert far.of(name) == pytest.approx(_render_alone(world, name, cam), rel=0.01)


def test_the_areas_of_wider_frames_are_what_those_frames_show() -> None:
    world = SimWorld(SceneConfig(width=1280, height=720, roster=("corn", "banana")))
    for w, h in ((640, 480), (1280, 720)):
        with SimCamera(world, w, h) as cam:
            areas = areas_for(cam.model)
            for name in ("corn", "banana"):
                assert areas.of(name) == pytest.approx(_render_alone(world, name, cam), rel=0.01)
    # With the same vertical field of view, 720 rows give (720 / 600)^2 the pixels of 600.
    ratio = areas.of("corn") / full_mask_area("corn")
    assert ratio == pytest.approx((720 / 600) ** 2, rel=0.03)


def test_an_object_alone_has_mask_ratio_one_at_any_frame_size_and_less_when_covered() -> None:
    world = SimWorld(SceneConfig(width=640, height=640, roster=("corn", "sponge")))
    for w, h in ((600, 600), (640, 480)):
        with SimCamera(world, w, h) as cam:
            detector = OracleDetector(world.class_of, cam.model)
            world.reset(OUT_OF_VIEW_Q)
            world.place([Placement("corn", 0.0, 0.0, 0.0)])
            world.settle(0.3)
            (alone,) = detector.detect(cam.read())
            world.place([Placement("sponge", 0.0, 0.0, 0.0, z=0.06)])
            world.settle(0.5)
            covered = next(d for d in detector.detect(cam.read()) if d.class_name == "corn")
        assert alone.mask_ratio == pytest.approx(1.0, abs=0.01), (w, h)
        assert covered.mask_ratio < 0.8


def test_areas_beside_the_calibration_round_trip_and_refuse_another_frame_size(
    tmp_path, world: SimWorld
) -> None:
    with SimCamera(world) as cam:
        camera = cam.model
    areas = areas_for(camera, ("corn", "sponge"))
    path = save_areas(areas_path(tmp_path / "calibration.json"), areas)
    assert path.name == "calibration.areas.json"
    back = load_areas(path, camera)
    assert back.pixels == {k: round(v, 1) for k, v in areas.pixels.items()}
    k = camera.intrinsics
    other = PinholeCamera(type(k)(640, 480, k.fx, k.fy, 319.5, 239.5), camera.T_table_camera)
    with pytest.raises(CalibrationError, match="600x600 frames, the camera gives 640x480"):
        load_areas(path, other)
    path.write_text(json.dumps({"version": 1, "width": 600}))
    with pytest.raises(CalibrationError, match="not a valid areas file"):
        load_areas(path, camera)
    with pytest.raises(CalibrationError, match="no such areas file"):
        load_areas(tmp_path / "none.json", camera)


def test_a_class_without_geometry_is_named(world: SimWorld) -> None:
    with SimCamera(world) as cam:
        with pytest.raises(ConfigError, match="unicorn"):
            areas_for(cam.model, ("corn", "unicorn"))
        with pytest.raises(ConfigError, match="only catalog classes"):
            areas_for(cam.model, ("corn",)).of("unicorn")


def test_silhouettes_are_counted_outside_the_frame_too(world: SimWorld) -> None:
    with SimCamera(world) as cam:
        camera = cam.model
    T = camera.T_table_camera.copy()
    T[0, 3] += 0.40  # the table origin now projects near the left edge of the frame
    shifted = PinholeCamera(camera.intrinsics, T)
    u = shifted.project(np.zeros((1, 3)))[0, 0]
    assert u < 60 and math.isfinite(u)
    # Half of the corn is off the frame; clipped, its area would be about half.
    assert areas_for(shifted).of("corn") == pytest.approx(areas_for(camera).of("corn"), rel=0.05)


@pytest.mark.slow
def test_calibrate_areas_measures_objects_from_views_of_each_alone(tmp_path) -> None:
    from PIL import Image
    from typer.testing import CliRunner

    from decograsp.cli import app
    from decograsp.perception.calibration import CalibrationReport, save_calibration

    world = SimWorld(SceneConfig(roster=("corn", "banana")))
    views = tmp_path / "views"
    views.mkdir()
    with SimCamera(world) as cam:
        camera = cam.model
        for name in ("corn", "banana"):
            world.reset(OUT_OF_VIEW_Q)
            world.place([Placement(name, 0.0, 0.0, 0.0)])
            world.settle(0.3)
            Image.fromarray(cam.read().rgb).save(views / f"{name}.png")
        world.reset(OUT_OF_VIEW_Q)
        empty = cam.read().rgb
    report = CalibrationReport(48, (0.1, 0.1), 10.0, 0.1, 0.1, 0.2, 0.1, 1.0)
    calibration = save_calibration(tmp_path / "calibration.json", camera, report, {})
    runner = CliRunner()
    args = ["calibrate", "areas", "--calibration", str(calibration), "--views", str(views)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    areas = load_areas(areas_path(calibration), camera)
    geometry = areas_for(camera)
    assert areas.of("sponge") == geometry.of("sponge")  # the others: from the geometry
    # M is now what this segmenter sees of each object alone (the banana's mask is about a
    # fifth short of its silhouette): the loop's ratio of that view is 1.
    segmenter = load_segmenter(MODEL)
    detector = SegmenterDetector(segmenter, camera, areas=areas)
    for name in ("corn", "banana"):
        assert areas.of(name) != geometry.of(name), name  # measured, not computed
        frame = Frame(np.array(Image.open(views / f"{name}.png")), 0.0, 0)
        (seen,) = [d for d in detector.detect(frame) if d.class_name == name]
        assert seen.mask_ratio == pytest.approx(1.0, abs=0.03), name
    Image.fromarray(empty).save(views / "sponge.png")
    result = runner.invoke(app, args)
    assert result.exit_code != 0 and "no sponge found in its view" in result.output
    (views / "sponge.png").rename(views / "unicorn.png")
    result = runner.invoke(app, args)
    assert result.exit_code != 0 and "'unicorn': not a class of the model" in result.output
