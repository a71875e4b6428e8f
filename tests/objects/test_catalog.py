"""Tests of the object catalog: names, sets, and the geometric conventions of each class.

The geometry checks rasterise every class analytically (inside tests of the primitives on a
1 mm grid, no rendering), so they need no GL context.
"""

from __future__ import annotations

import itertools
import math
import re
from functools import cache

import mujoco
import numpy as np
import pytest

from decograsp.errors import ConfigError
from decograsp.objects.catalog import _CLASSES, CATALOG, ObjectClass, Part, classes_in, get_class

TRAIN_NAMES = {
    "detergent_bottle",
    "orange",
    "round_can",
    "rectangular_can",
    "cup",
    "pudding_box",
    "electric_drill",
}

STEP = 0.001  # raster pitch, m
GRID = 200  # the raster covers [-GRID, GRID] * STEP on x and y
PAD_BAND = (0.008, 0.030)  # z range the finger pads are sure to cover, m
ARITY = {"box": 3, "cylinder": 2, "capsule": 2, "ellipsoid": 3, "sphere": 1}

ALL = [c.name for c in _CLASSES]


# ---- analytic geometry of the primitives -------------------------------------------------


def rotation(euler: tuple[float, float, float]) -> np.ndarray:
    """Rotation matrix of intrinsic x-y-z Euler angles (MuJoCo's default ``eulerseq``)."""
    a, b, c = euler
    rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    rz = np.array([[math.cos(c), -math.sin(c), 0], [math.sin(c), math.cos(c), 0], [0, 0, 1]])
    return rx @ ry @ rz


def half_extent(part: Part) -> np.ndarray:
    """Exact half-extents of the part's axis-aligned bounding box in the object frame."""
    r = rotation(part.euler)
    s = np.asarray(part.size, dtype=float)
    axis = np.abs(r[:, 2])
    if part.shape == "box":
        return np.abs(r) @ s
    if part.shape == "cylinder":
        return s[1] * axis + s[0] * np.sqrt(np.clip(1.0 - axis**2, 0.0, None))
    if part.shape == "capsule":
        return s[1] * axis + s[0]
    if part.shape == "ellipsoid":
        return np.sqrt(((r * s) ** 2).sum(axis=1))
    return np.full(3, s[0])


def inside(part: Part, pts: np.ndarray) -> np.ndarray:
    """Which of the points (N x 3, object frame) lie inside the part."""
    q = (pts - np.asarray(part.pos)) @ rotation(part.euler)
    s = np.asarray(part.size, dtype=float) + 1e-9
    if part.shape == "box":
        return np.all(np.abs(q) <= s, axis=1)
    if part.shape == "cylinder":
        return (q[:, 0] ** 2 + q[:, 1] ** 2 <= s[0] ** 2) & (np.abs(q[:, 2]) <= s[1])
    if part.shape == "capsule":
        dz = q[:, 2] - np.clip(q[:, 2], -s[1], s[1])
        return q[:, 0] ** 2 + q[:, 1] ** 2 + dz**2 <= s[0] ** 2
    if part.shape == "ellipsoid":
        return ((q / s) ** 2).sum(axis=1) <= 1.0
    return (q**2).sum(axis=1) <= s[0] ** 2


def z_range(cls: ObjectClass) -> tuple[float, float]:
    """Lowest and highest point of the object above the table, metres."""
    lo = min(p.pos[2] - half_extent(p)[2] for p in cls.parts)
    hi = max(p.pos[2] + half_extent(p)[2] for p in cls.parts)
    return lo, hi


@cache
def top_view(name: str) -> np.ndarray:
    """Top-view silhouette: (N, 2) xy centres of the covered 1 mm cells, object frame."""
    cls = CATALOG[name]
    mask = np.zeros((2 * GRID + 1, 2 * GRID + 1), dtype=bool)
    for p in cls.parts:
        c, e = np.asarray(p.pos), half_extent(p)
        lo = np.floor((c - e) / STEP).astype(int)
        hi = np.ceil((c + e) / STEP).astype(int)
        ix, iy, iz = (np.arange(lo[k], hi[k] + 1) for k in range(3))
        gx, gy, gz = np.meshgrid(ix, iy, iz, indexing="ij")
        pts = np.stack([gx.ravel(), gy.ravel(), gz.ravel()], axis=1) * STEP
        hit = inside(p, pts).reshape(gx.shape).any(axis=2)
        mask[np.ix_(ix + GRID, iy + GRID)] |= hit
    i, j = np.nonzero(mask)
    return np.stack([i - GRID, j - GRID], axis=1) * STEP


def grasp_slice(cls: ObjectClass) -> np.ndarray:
    """y of the material in the plane x = 0 inside the pad band (sorted, 0.5 mm grid)."""
    ys = np.arange(-0.1, 0.1 + 1e-9, 0.0005)
    zs = np.arange(PAD_BAND[0], PAD_BAND[1] + 1e-9, 0.001)
    gy, gz = np.meshgrid(ys, zs, indexing="ij")
    pts = np.stack([np.zeros(gy.size), gy.ravel(), gz.ravel()], axis=1)
    hit = np.zeros(len(pts), dtype=bool)
    for p in cls.parts:
        hit |= inside(p, pts)
    return np.unique(pts[hit, 1])


def extents(xy: np.ndarray) -> np.ndarray:
    """Extent of a silhouette along x and y, metres."""
    return xy.max(axis=0) - xy.min(axis=0) + STEP


# ---- names and sets ----------------------------------------------------------------------


def test_catalog_has_28_unique_classes() -> None:
    assert len(_CLASSES) == 28
    assert len(CATALOG) == 28
    assert len(set(ALL)) == 28
    assert all(re.fullmatch(r"[a-z][a-z0-9_]*", n) for n in ALL)


def test_set_sizes_and_names() -> None:
    train = classes_in("train")
    world = classes_in("world")
    assert len(train) == 7
    assert len(world) == 21
    assert {c.name for c in train} == TRAIN_NAMES
    assert {"corn", "red_pepper", "toy_mouse"} <= {c.name for c in world}
    assert all(c.set in ("train", "world") for c in _CLASSES)


def test_train_classes_cite_ycb() -> None:
    for c in classes_in("train"):
        assert re.search(r"YCB \d{3}_[a-z_]+", c.source), c.name


def test_get_class() -> None:
    assert get_class("corn") is CATALOG["corn"]
    with pytest.raises(ConfigError, match="unknown object class 'teapot'"):
        get_class("teapot")


def test_classes_in_rejects_bad_set() -> None:
    with pytest.raises(ConfigError, match="unknown object set"):
        classes_in("test")  # type: ignore[arg-type]


# ---- per-class properties ----------------------------------------------------------------


@pytest.mark.parametrize("name", ALL)
def test_parts_and_mass(name: str) -> None:
    c = CATALOG[name]
    assert 0.01 <= c.mass <= 2.0
    assert 1 <= len(c.parts) <= 6
    assert c.source.strip()
    for p in c.parts:
        assert len(p.size) == ARITY[p.shape], p
        assert all(s > 0 for s in p.size), p
        assert p.volume() > 0
    for rgba in [c.rgba] + [p.rgba for p in c.parts if p.rgba is not None]:
        assert len(rgba) == 4
        assert all(0.0 <= v <= 1.0 for v in rgba)


def test_class_colours_are_distinct() -> None:
    for a, b in itertools.combinations(_CLASSES, 2):
        d = math.dist(a.rgba[:3], b.rgba[:3])
        assert d >= 0.12, f"{a.name} and {b.name} have nearly the same colour ({d:.3f})"


@pytest.mark.parametrize("name", ALL)
def test_rests_on_table_and_fits_under_gripper(name: str) -> None:
    lo, hi = z_range(CATALOG[name])
    assert lo == pytest.approx(0.0, abs=2e-4)
    assert hi <= 0.11


@pytest.mark.parametrize("name", ALL)
def test_origin_is_silhouette_centroid(name: str) -> None:
    xy = top_view(name)
    assert np.allclose(xy.mean(axis=0), 0.0, atol=0.003), xy.mean(axis=0)


@pytest.mark.parametrize("name", ALL)
def test_top_view_shape_and_axis(name: str) -> None:
    c = CATALOG[name]
    xy = top_view(name)
    ex, ey = extents(xy)
    evals, evecs = np.linalg.eigh(np.cov(xy.T))
    if c.symmetric:
        assert max(ex, ey) / min(ex, ey) <= 1.15
    else:
        assert ex / ey >= 1.3, "x must be the long top-view axis"
        assert evals[1] / evals[0] >= 1.3, "PCA orientation is ill defined"
        major = evecs[:, 1]
        assert abs(major[0]) >= math.cos(math.radians(5.0)), "PCA major axis is not x"


@pytest.mark.parametrize("name", ALL)
def test_graspable_at_origin(name: str) -> None:
    c = CATALOG[name]
    ys = grasp_slice(c)
    assert ys.size, "no material in the pad band at x = 0"
    assert np.any(np.abs(ys) < 1e-9), "no material at the origin in the pad band"
    assert 0.020 <= ys.max() - ys.min() <= 0.090
    xy = top_view(name)
    near = xy[np.abs(xy[:, 0]) <= 0.015]
    assert extents(near)[1] <= 0.100, "open fingers (110 mm) would not pass the object"


@pytest.mark.parametrize("name", ALL)
def test_bounds_contain_the_top_view_tightly(name: str) -> None:
    xy = top_view(name)
    hx, hy, top = CATALOG[name].bounds()
    assert np.abs(xy[:, 0]).max() <= hx + STEP and np.abs(xy[:, 1]).max() <= hy + STEP
    # Tight: the silhouette reaches the box on x and y (within a few mm of rasterisation).
    assert np.abs(xy[:, 0]).max() >= hx - 0.006 and np.abs(xy[:, 1]).max() >= hy - 0.012
    assert 0.02 < top <= 0.11


# ---- physics -----------------------------------------------------------------------------


_GEOM = {
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    "ellipsoid": mujoco.mjtGeom.mjGEOM_ELLIPSOID,
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
}


def _scene(c: ObjectClass) -> mujoco.MjModel:
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.002
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1.0, 1.0, 0.1])
    body = spec.worldbody.add_body(name="obj")
    body.add_freejoint()
    total = sum(p.volume() for p in c.parts)
    for p in c.parts:
        quat = np.zeros(4)
        mujoco.mju_euler2Quat(quat, np.asarray(p.euler, dtype=float), "xyz")
        body.add_geom(
            type=_GEOM[p.shape],
            size=list(p.size) + [0.0] * (3 - len(p.size)),
            pos=list(p.pos),
            quat=list(quat),
            mass=c.mass * p.volume() / total,
        )
    return spec.compile()


@pytest.mark.parametrize("name", ALL)
def test_analytic_frames_match_mujoco(name: str) -> None:
    c = CATALOG[name]
    m = _scene(c)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    for k, p in enumerate(c.parts, start=1):
        assert np.allclose(d.geom_xmat[k].reshape(3, 3), rotation(p.euler), atol=1e-9)
        assert np.allclose(d.geom_xpos[k], p.pos, atol=1e-9)


@pytest.mark.parametrize("name", ALL)
def test_rests_stably(name: str) -> None:
    m = _scene(CATALOG[name])
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    while d.time < 1.5:
        mujoco.mj_step(m, d)
    drift = np.hypot(d.qpos[0], d.qpos[1])
    tilt = 2.0 * math.degrees(math.acos(min(1.0, abs(d.qpos[3]))))
    assert drift < 0.005, f"slid or rolled {drift * 1000:.1f} mm"
    assert tilt < 5.0, f"tipped {tilt:.1f} deg"
    assert np.abs(d.qvel).max() < 0.05, "still moving"
