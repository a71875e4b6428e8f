"""Generator versions: v3 pinned byte for byte, v4's mix, lights, negatives and pairs."""

import hashlib
import json
import math
from collections import Counter

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from decograsp.cameras.sim import SimCamera
from decograsp.cli import app
from decograsp.errors import ConfigError
from decograsp.objects.catalog import ObjectSet, class_names
from decograsp.perception.data import mix
from decograsp.perception.data.coco import check_images, load_dataset
from decograsp.perception.data.dataset import SegmentationDataset
from decograsp.perception.data.synthetic import (
    PARTS,
    GeneratorSettings,
    ImageJob,
    SceneSampler,
    close_sampler,
    generate,
    render_image,
)
from decograsp.robots.base import HOVER_Z
from decograsp.robots.sim_ur5 import SimUR5
from decograsp.sim import layouts
from decograsp.sim.randomize import (
    DomainRandomizer,
    LightRanges,
    RandomizationConfig,
    is_test_colour,
)
from decograsp.sim.scene import SceneConfig
from decograsp.sim.world import SimWorld

CLASSES = class_names(ObjectSet.world)

# sha256 of every file of generate(out, 10, seed=2024, 64, 64), taken from the code before
# generator v4 existed (commit 5de510d): version 3 must keep rendering exactly these bytes,
# because the shipped model's card reproduces with them. Images 0-9 hold single, scattered
# and cluster layouts with the arm at home, above and at the clear view.
V3_SHA256 = {
    "annotations.json": "0e02240ccd15328c7422c74bea939f8920ba37157b34e8ea7d57016e2f2b7d33",
    "generator.json": "55357c60d08dae1d1cc2be1968e246b1812e531c165804799b56d5625593da70",
    "images/000000.png": "c3925b1e6fa37270d449483274dabed56c0ae30e765a6f35919f107796c03035",
    "images/000001.png": "f6305311be18a9b7d33198a083a28c321605df2eccdaeef8c2ef4a5d7531d59c",
    "images/000002.png": "dc347aecacc7059e74deecbf999ded8104350b71359ba331391170720702bde6",
    "images/000003.png": "e0f320402b642bdd4a4cfd515d8cb26ceddc0bd0cf81354c63b41ecfc616cf9e",
    "images/000004.png": "2642129bd0bcfda4c7e2984f9962a4f5a60b000534ce7840e908b85761567aa3",
    "images/000005.png": "fac6c5a88dae8cf94072dc5d2842044b3e49a0fc7b902daa0c891585c74f7eda",
    "images/000006.png": "6b39c8c3ef5d66bd3faf2e22cb15ed06df6cc5f8a40517fe570bb5617682fac4",
    "images/000007.png": "35a0b8932078fc05b01846ea4e76646d5914538ce1abdedc85592b7180305026",
    "images/000008.png": "9cc4075a90dd3711e354b335a9f885901af173cdc152bb1473ba32cfb59fc391",
    "images/000009.png": "4a6d46e8ecd4d47acb40dc6b9c7650b54c239026e546e936ae2a5ab39b69d1be",
    "parts/000000.json": "fa69755c580d95096bff16502317d422b4130e4638a76c7f9af64a7676facb87",
    "parts/000001.json": "d205eda9ceff0f3c5370c8e457810a3476bf282bd5205458b0d78dd4819fe7c6",
    "parts/000002.json": "b19cb58ccbca45717510669d33b4317b85c9b03ccc47f66bdf846b40fe464683",
    "parts/000003.json": "7dbf3e4d2a64e3793dac07d28a805f14128e02ee01bff8dfcf601b02a8358d71",
    "parts/000004.json": "a5f7685384045ce87e0a7812bb336d6f2dd3407cfdcfb1e58b39f73b7ed59dea",
    "parts/000005.json": "7a3f9afb68dba38b131feeafd5c33c7d1c6a894aa1d129fb37e6832b107e614c",
    "parts/000006.json": "90741612224acfb514b33bd8d87ab095dd2276060bdb7ecf04dda654366d4c90",
    "parts/000007.json": "00025bbd44ff0abbcd2f4b026b327618c613eb1853e6aba5d2c860be60fae788",
    "parts/000008.json": "776cbf1134ff5eed1bd0a37cdda6b3745a865317c2358dadc073b0fd95818b2a",
    "parts/000009.json": "6a9c94df4bdb8a9fcd02adec0c6c5960f7d7049254f6c54fe81ac719126598db",
}


def _sha256s(root) -> dict[str, str]:
    return {
        p.relative_to(root).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def test_version_3_is_the_default_and_renders_the_bytes_it_always_did(tmp_path) -> None:
    generate(tmp_path / "default", 10, 2024, 64, 64, progress=False)
    assert _sha256s(tmp_path / "default") == V3_SHA256
    generate(tmp_path / "v3", 10, 2024, 64, 64, progress=False, version=3)
    assert _sha256s(tmp_path / "v3") == V3_SHA256


def test_unknown_versions_are_refused_before_anything_is_written(tmp_path) -> None:
    for bad in (1, 2, 5, True):
        with pytest.raises(ConfigError, match="generator versions are 3, 4"):
            generate(tmp_path / "ds", 1, 0, 64, 64, progress=False, version=bad)
    assert not (tmp_path / "ds").exists()
    result = CliRunner().invoke(
        app, ["data", "generate", "--out", str(tmp_path / "ds"), "--generator", "5"]
    )
    assert result.exit_code == 2 and "--generator" in result.output  # a usage error
    assert not (tmp_path / "ds").exists()


def test_a_v3_folder_is_not_resumed_as_v4(tmp_path) -> None:
    generate(tmp_path, 1, 0, 64, 64, progress=False)
    with pytest.raises(ConfigError, match="version differ"):
        generate(tmp_path, 1, 0, 64, 64, progress=False, version=4)


def test_the_command_writes_version_4_on_request(tmp_path) -> None:
    out = tmp_path / "ds"
    args = ["data", "generate", "--out", str(out), "--images", "1", "--width", "64"]
    result = CliRunner().invoke(app, [*args, "--height", "64", "--generator", "4"])
    assert result.exit_code == 0, result.output
    assert json.loads((out / "generator.json").read_text())["version"] == 4
    assert load_dataset(out).info["version"] == 4


def test_v4_image_i_depends_only_on_seed_and_i(tmp_path) -> None:
    generate(tmp_path, 3, 9, 64, 64, progress=False, version=4)
    settings = GeneratorSettings(3, 9, 64, 64, CLASSES, 4)
    close_sampler()
    try:  # another order, in a sampler that rendered something else first
        for i in (2, 0):
            png = render_image(ImageJob(settings, i)).png
            assert png == (tmp_path / "images" / f"{i:06d}.png").read_bytes(), i
    finally:
        close_sampler()
    v3 = render_image(ImageJob(GeneratorSettings(3, 9, 64, 64, CLASSES, 3), 0)).png
    close_sampler()
    assert v3 != (tmp_path / "images" / "000000.png").read_bytes()


def test_an_empty_table_is_a_valid_coco_image_without_annotations(tmp_path) -> None:
    seed = _first_seeds()["empty"]
    generate(tmp_path, 1, seed, 64, 64, progress=False, version=4)
    part = json.loads((tmp_path / PARTS / "000000.json").read_text())
    assert part["drawn"]["layout"] == "empty" and part["drawn"]["objects"] == 0
    assert part["annotations"] == []
    ds = load_dataset(tmp_path)
    check_images(ds)
    assert len(ds.images) == 1 and ds.annotations == {0: []}
    for augment in (False, True):
        image, target = SegmentationDataset(ds, 48, augment=augment)[0]
        assert image.shape == (3, 48, 48)
        assert target["boxes"].shape == (0, 4) and target["labels"].shape == (0,)
        assert target["masks"].shape == (0, 48, 48)


@pytest.mark.slow
def test_mask_rcnn_trains_on_an_empty_image(tmp_path) -> None:
    from decograsp.perception.segmenter import build_model
    from decograsp.perception.segmenter_config import preset

    generate(tmp_path, 1, _first_seeds()["empty"], 64, 64, progress=False, version=4)
    image, target = SegmentationDataset(load_dataset(tmp_path), 64, augment=False)[0]
    model = build_model(preset("lite", CLASSES)).train()
    losses = model([image], [target])
    assert all(torch.isfinite(v) for v in losses.values())
    assert float(losses["loss_mask"].detach()) == 0.0  # no instance: nothing to learn a mask from
    sum(losses.values()).backward()


def _binomial_ok(count: int, n: int, p: float, sigmas: float = 3.5) -> bool:
    return abs(count - n * p) <= sigmas * math.sqrt(n * p * (1 - p)) + 0.5


def test_the_mix_and_arm_draws_follow_their_shares() -> None:
    assert math.isclose(sum(mix.MIX.values()), 1.0) and math.isclose(sum(mix.ARM.values()), 1.0)
    rng = np.random.default_rng(0)
    n = 4000
    kinds = Counter(mix.draw_mix(rng) for _ in range(n))
    arms = Counter(mix._choose(rng, mix.ARM) for _ in range(n))
    for shares, counts in ((mix.MIX, kinds), (mix.ARM, arms)):
        assert set(counts) == set(shares)
        for key, p in shares.items():
            assert _binomial_ok(counts[key], n, p), (key, counts[key] / n, p)


def _first_seeds() -> dict[str, int]:
    """For every mix kind, the smallest seed whose image 0 is of that kind."""
    world = SimWorld(SceneConfig(width=64, height=64, roster=CLASSES, shadows=True))
    randomizer = DomainRandomizer(world, RandomizationConfig(lighting=LightRanges()))
    seeds: dict[str, int] = {}
    for seed in range(500):
        rng = np.random.default_rng([seed, 0])
        randomizer.apply(rng)
        seeds.setdefault(mix.draw_mix(rng), seed)
        if len(seeds) == len(mix.MIX):
            return seeds
    raise AssertionError(f"only {sorted(seeds)} in 500 seeds")


@pytest.mark.slow
def test_every_v4_mix_kind_renders_what_its_record_says() -> None:
    # The shares themselves: test_the_mix_and_arm_draws_follow_their_shares (4000 draws).
    sampler = SceneSampler(64, 64, CLASSES, version=4)
    arms = set()
    try:
        for kind, seed in _first_seeds().items():
            _, anns, d = sampler.sample(np.random.default_rng([seed, 0]), 0)
            assert d["layout"] == kind, (kind, seed)
            arms.add(d["arm"])
            if kind == "empty":
                assert anns == [] and d["objects"] == 0
            if kind == "near_empty":
                assert 1 <= d["objects"] <= 2
            if kind == "touching":
                assert d["touching_pairs"] >= 1
            if d["arm"] == "hover":
                z = sampler.world.tcp_position()[2]
                assert abs(z - HOVER_Z) <= mix.HOVER_BAND + 0.003, z
                assert d["hover_over"] in ("object", "between", "table")
            assert not is_test_colour(np.array(d["table_rgb"]), 0.12)
    finally:
        sampler.close()
    assert len(arms) >= 2  # the arm is drawn per image, not fixed


_LIGHT_FIELDS = (
    "light_pos",
    "light_dir",
    "light_diffuse",
    "light_specular",
    "light_ambient",
    "light_castshadow",
    "light_cutoff",
)


def _lights(world: SimWorld) -> dict[str, np.ndarray]:
    m = world.model
    out = {f: getattr(m, f).copy() for f in _LIGHT_FIELDS}
    for k in ("ambient", "diffuse", "specular"):
        out[f"headlight_{k}"] = getattr(m.vis.headlight, k).copy()
    return out


def test_v4_lights_and_shadows_vary_and_restore_puts_them_back() -> None:
    world = SimWorld(SceneConfig(width=64, height=64, roster=CLASSES, shadows=True))
    compiled = _lights(world)
    randomizer = DomainRandomizer(world, RandomizationConfig(lighting=LightRanges()))
    draws = []
    for seed in range(8):
        record = randomizer.apply(np.random.default_rng(seed))
        draws.append(_lights(world))
        assert record["shadows"] == bool(world.model.light_castshadow.any())
        assert world.model.light_castshadow.sum() <= 1
    for key in compiled:
        values = {draws[k][key].tobytes() for k in range(8)}
        assert len(values) > 1, key  # every light field and the headlight are drawn
        assert any(not np.array_equal(d[key], compiled[key]) for d in draws), key
    # Every light still points at the table: its axis meets the top within the aim.
    m = world.model
    for i in range(m.nlight):
        t = -m.light_pos[i, 2] / m.light_dir[i, 2]
        assert np.all(np.abs((m.light_pos[i] + t * m.light_dir[i])[:2]) <= 0.3 + 1e-9)
    randomizer.restore()
    for key, value in _lights(world).items():
        np.testing.assert_array_equal(value, compiled[key], err_msg=key)


def test_v3_lights_keep_their_compiled_shadows_and_directions() -> None:
    world = SimWorld(SceneConfig(width=64, height=64, roster=CLASSES))
    compiled = _lights(world)
    randomizer = DomainRandomizer(world)
    randomizer.apply(np.random.default_rng(0))
    after = _lights(world)
    for key in ("light_dir", "light_castshadow", "light_specular", "headlight_diffuse"):
        np.testing.assert_array_equal(after[key], compiled[key], err_msg=key)


def test_a_shadow_changes_the_picture() -> None:
    world = SimWorld(SceneConfig(width=96, height=96, roster=CLASSES, shadows=True))
    camera = SimCamera(world)
    rgbs = []
    try:
        for p in (0.0, 1.0):
            config = RandomizationConfig(lighting=LightRanges(shadow_probability=p))
            randomizer = DomainRandomizer(world, config)
            randomizer.apply(np.random.default_rng(5))
            layouts.apply(world, layouts.scattered(world, np.random.default_rng(5), n_objects=6))
            assert bool(world.model.light_castshadow.any()) == bool(p)
            rgbs.append(camera.read().rgb.astype(int))
            randomizer.restore()
    finally:
        camera.close()
    assert np.abs(rgbs[0] - rgbs[1]).max() > 20


def test_v4_keeps_the_test_colours_out_exactly_as_v3() -> None:
    world = SimWorld(SceneConfig(width=64, height=64, roster=CLASSES, shadows=True))
    v3, v4 = (
        DomainRandomizer(world),
        DomainRandomizer(world, RandomizationConfig(lighting=LightRanges())),
    )
    for seed in range(300):
        a = v3.apply(np.random.default_rng(seed))
        b = v4.apply(np.random.default_rng(seed))
        # The table is drawn first, from the same stream: the same colours, the same rule.
        assert (a["table_rgb"], a["table_texture"]) == (b["table_rgb"], b["table_texture"])
        assert not is_test_colour(np.array(b["table_rgb"]), v4.config.min_colour_distance)
    v4.restore()


def test_touching_pairs_touch_without_overlapping() -> None:
    world = SimWorld(SceneConfig(width=64, height=64, roster=CLASSES))
    made_total = 0
    for seed in range(6):
        rng = np.random.default_rng(seed)
        layout, info = mix.sample_layout(world, rng, "touching")
        names = [p.name for p in layout.placements]
        world.reset()
        world.place(layout.placements)
        d = [mix.surface_distance(world, a, b) for k, a in enumerate(names) for b in names[k + 1 :]]
        close = sum(v < mix.TOUCHING for v in d)
        assert close >= info["touching_pairs"], (seed, info, sorted(d)[:3])
        assert min(d) > 0.0  # touching, not interpenetrating
        made_total += info["touching_pairs"]
        layouts.apply(world, layout)  # and the physics leaves the pairs (nearly) touching
        after = sorted(
            mix.surface_distance(world, a, b) for k, a in enumerate(names) for b in names[k + 1 :]
        )
        assert sum(v < 0.005 for v in after) >= info["touching_pairs"], (seed, after[:3])
    assert made_total >= 6  # at least one pair a layout


def test_hover_poses_are_at_hover_height_over_objects() -> None:
    world = SimWorld(SceneConfig(width=64, height=64, roster=CLASSES))
    robot = SimUR5(world)
    seen = Counter()
    for seed in range(60):
        rng = np.random.default_rng(seed)
        layout = layouts.scattered(world, rng, n_objects=4)
        q, kind, over = mix.arm_pose(robot, world, layout, rng)
        if kind != "hover":
            continue
        world.set_arm_joints(q)
        x, y, z = world.tcp_position()
        assert abs(z - HOVER_Z) <= mix.HOVER_BAND + 0.003
        xy = [(p.x, p.y) for p in layout.placements]
        mids = [((a[0] + b[0]) / 2, (a[1] + b[1]) / 2) for a in xy for b in xy if a != b]
        targets = xy if over == "object" else mids
        assert min(math.hypot(x - tx, y - ty) for tx, ty in targets) < 0.005, over
        seen[over] += 1
    assert seen["object"] >= 3 and seen["between"] >= 3


def test_v4_scales_jittered_objects_as_rigid_bodies_and_restores_them() -> None:
    world = SimWorld(SceneConfig(width=64, height=64, roster=CLASSES))
    m = world.model
    compiled = {f: getattr(m, f).copy() for f in ("bvh_aabb", "body_ipos", "body_inertia")}
    rigid = DomainRandomizer(world, RandomizationConfig(rigid_scaling=True))
    rigid.apply(np.random.default_rng(3))
    for name in world.object_names:
        g, b = world.object_geoms[name][0], world.object_body[name]
        s = m.geom_size[g][0] / rigid._saved["geom_size"][g][0]
        first, count = m.body_bvhadr[b], m.body_bvhnum[b]
        np.testing.assert_allclose(
            m.bvh_aabb[first : first + count], compiled["bvh_aabb"][first : first + count] * s
        )
        np.testing.assert_allclose(m.body_ipos[b], compiled["body_ipos"][b] * s)
        np.testing.assert_allclose(m.body_inertia[b], compiled["body_inertia"][b] * s * s)
    rigid.restore()
    plain = DomainRandomizer(world)  # v1-v3: the sizes jitter, the bodies do not
    plain.apply(np.random.default_rng(3))
    for f, v in compiled.items():
        np.testing.assert_array_equal(getattr(m, f), v)
    plain.restore()
