"""Building the loop's detector: each filter is one setting, for either perception."""

from dataclasses import asdict, replace

import numpy as np

from decograsp.cameras.sim import SimCamera
from decograsp.experiments.settings import RunSettings, settings_from_json
from decograsp.loop.build import make_detector, needs_depth
from decograsp.loop.config import LoopConfig
from decograsp.perception.depth import DepthFilter
from decograsp.sim import layouts
from decograsp.sim.world import SimWorld


def test_depth_filter_setting_reaches_the_detector_and_drops_nothing_real(
    clean_world: SimWorld,
) -> None:
    layouts.apply(
        clean_world, layouts.make_layout("scattered", clean_world, np.random.default_rng(1))
    )
    with SimCamera(clean_world, depth=True) as camera:
        plain = make_detector(None, clean_world, camera, LoopConfig())
        filtered = make_detector(None, clean_world, camera, LoopConfig(depth_filter=True))
        assert plain.depth_filter is None
        assert isinstance(filtered.depth_filter, DepthFilter)
        frame = camera.read()
        # true masks all stand above the table: the filter keeps every one of them
        assert [d.class_name for d in filtered.detect(frame)] == [
            d.class_name for d in plain.detect(frame)
        ]
        assert len(plain.detect(frame)) >= 5


def test_run_files_record_the_depth_and_arm_filters() -> None:
    settings = RunSettings(trials=1, seed=0, loop=LoopConfig(depth_filter=True, arm_filter=True))
    assert settings_from_json(asdict(settings)) == settings
    assert settings_from_json({"trials": 1, "seed": 0}).loop.arm_filter is False


def test_the_clearing_options_are_recorded_and_reach_the_camera() -> None:
    on = {"grasp_height": True, "landing": True, "memory": True}
    flat = settings_from_json({"trials": 1, "seed": 0, **on, "tray": True})  # a flat file
    settings = RunSettings(trials=1, seed=0, loop=LoopConfig(**on), tray=True)
    assert flat == settings == settings_from_json(asdict(settings))
    old = settings_from_json({"trials": 1, "seed": 0})  # a run file from before them
    assert not (old.loop.grasp_height or old.loop.landing or old.loop.memory or old.tray)
    assert needs_depth(None, settings.loop) and not needs_depth(None, old.loop)
    paper = LoopConfig(grasp_height=False, landing=False, memory=False)
    assert needs_depth(None, replace(paper, landing=True)) and not needs_depth(None, paper)


def test_every_entry_point_defaults_to_the_same_loop() -> None:
    from decograsp.demo import DemoSettings
    from decograsp.experiments.settings import RealRunSettings
    from decograsp.loop.config import CLEARING

    chosen = (CLEARING.grasp_height, CLEARING.landing, CLEARING.memory)
    real = RealRunSettings(trials=1, seed=0, robot_ip="r", gripper_ip="g", calibration="c")
    for s in (RunSettings(trials=1, seed=0), DemoSettings(), real):
        assert s.loop == LoopConfig(), type(s).__name__
    loop = LoopConfig()
    assert (loop.grasp_height, loop.landing, loop.memory) == chosen
    assert RunSettings(trials=1, seed=0).tray == DemoSettings().tray == CLEARING.tray


def test_the_command_line_defaults_to_the_same_clearing_options() -> None:
    import typer

    from decograsp.cli import app
    from decograsp.loop.config import CLEARING

    group = typer.main.get_command(app)
    chosen = asdict(CLEARING)
    for name in ("demo", "experiment", "run-real"):
        command = group.commands[name]  # type: ignore[attr-defined]
        defaults = {p.name: p.default for p in command.params if p.name in chosen}
        assert defaults == {k: v for k, v in chosen.items() if k in defaults}, name
        assert set(defaults) >= {"grasp_height", "landing", "memory"}, name
