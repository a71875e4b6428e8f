"""Domain randomisation of the simulated cell, for perception training data.

Every draw comes from the generator passed in, and :meth:`DomainRandomizer.restore` puts
the model back exactly, so randomised and plain scenes can share one world. Only model
fields that MuJoCo reads at run time are changed (colours, materials, lights, camera pose,
geom sizes with their bounding volumes); nothing is recompiled.

The paper's three test tables (white, brown, green) are kept out of the table colours on
purpose: they are the test conditions of the perception and the experiments.

Lighting has two schemes: the compiled lights jittered (intensities and small position
shifts, shadows as compiled: the data generator's version 3) and, with
:class:`LightRanges`, the wide one of version 4 (lights anywhere over the table aimed at a
random point of it, diffuse, specular and ambient colours, the headlight, and shadows
switched on or off per image).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from decograsp.sim.scene import CAMERA_NAME, TABLE_COLOURS, TABLE_TEXTURES
from decograsp.sim.world import SimWorld


@dataclass(frozen=True)
class RandomizationConfig:
    """Ranges of the randomisation (all uniform unless stated).

    Attributes:
        min_colour_distance: Table colours are redrawn while their RGB distance to any
            of the paper's test tables is below this: about 7 % per channel keeps the test
            colours and their near neighbours out, while greys as bright as the white
            test table still occur.
        light_table_probability: Chance that the table is drawn from light, weakly tinted
            greys (``light_grey`` plus ``light_tint``) instead of uniformly over RGB. A
            uniform draw almost never gives a light table, so white objects would seldom
            be seen on a background of similar brightness. The test white itself stays
            excluded.
        light_grey: Range of the grey level of a light table.
        light_tint: Per-channel tint added to a light table's grey.
        texture_probability: Chance that the table gets a tinted texture.
        light_diffuse: Range of each light's diffuse intensity.
        ambient: Range of the headlight's ambient intensity.
        light_shift: Light position jitter, metres.
        camera_shift: Camera x/y jitter, metres.
        camera_height: Camera height jitter, metres.
        camera_tilt: Camera tilt jitter about x and y, radians.
        camera_roll: Camera rotation about its axis, radians.
        fovy_jitter: Field of view jitter, degrees.
        brightness: Multiplicative object colour jitter.
        hue_jitter: Additive per-channel object colour jitter.
        size_jitter: Object scale range (relative).
        rigid_scaling: Scale a jittered object as a rigid body: the collision midphase's
            bounding boxes, the centre of mass and the inertia with its geoms. Without it
            the midphase keeps the compiled boxes, so a grown object can sink into a
            neighbour and a pile left to settle keeps creeping. False keeps the renders
            of generator version 3.
        lighting: The wide light draws of generator version 4; ``None`` keeps the
            compiled lights' jitter (``light_diffuse``, ``ambient``, ``light_shift``) and
            its random stream.
    """

    min_colour_distance: float = 0.12
    light_table_probability: float = 0.5
    light_grey: tuple[float, float] = (0.6, 1.0)
    light_tint: float = 0.08
    texture_probability: float = 0.5
    light_diffuse: tuple[float, float] = (0.25, 0.85)
    ambient: tuple[float, float] = (0.1, 0.4)
    light_shift: float = 0.5
    camera_shift: float = 0.015
    camera_height: float = 0.03
    camera_tilt: float = math.radians(1.5)
    camera_roll: float = math.radians(3.0)
    fovy_jitter: float = 1.0
    brightness: tuple[float, float] = (0.75, 1.2)
    hue_jitter: float = 0.06
    size_jitter: tuple[float, float] = (0.92, 1.08)
    lighting: LightRanges | None = None
    rigid_scaling: bool = False


@dataclass(frozen=True)
class LightRanges:
    """Generator version 4's lighting: wide enough to hold the test tables' lights and shadows.

    The test tables are lit from one side, cast shadows and show highlights, which lights
    kept near their compiled places (and a world compiled without shadows) never show;
    these draws give all of that per image.

    Attributes:
        shadow_probability: Chance that the image has shadows; then one light, drawn at
            random, casts them (the world must be compiled with ``shadows=True``).
        diffuse: Range of each light's diffuse intensity (times a per-channel tint).
        tint: Lowest per-channel factor of a light's colour (1 is white).
        specular: Range of each light's specular intensity (highlights).
        light_ambient: Range of each light's ambient intensity.
        headlight_ambient: Range of the headlight's ambient intensity.
        headlight_diffuse: Range of the headlight's diffuse intensity.
        headlight_specular: Range of the headlight's specular intensity.
        spread: Half side of the square, metres, in which each light's x and y are drawn.
        height: Range of the lights' height above the table, metres.
        aim: Half side of the square on the table each light points at, metres.
        cutoff: Range of the spot lights' cutoff angle, degrees.
    """

    shadow_probability: float = 0.6
    diffuse: tuple[float, float] = (0.1, 1.0)
    tint: float = 0.85
    specular: tuple[float, float] = (0.0, 0.5)
    light_ambient: tuple[float, float] = (0.0, 0.1)
    headlight_ambient: tuple[float, float] = (0.05, 0.45)
    headlight_diffuse: tuple[float, float] = (0.05, 0.5)
    headlight_specular: tuple[float, float] = (0.0, 0.2)
    spread: float = 1.2
    height: tuple[float, float] = (0.8, 2.5)
    aim: float = 0.3
    cutoff: tuple[float, float] = (30.0, 70.0)


def is_test_colour(rgb: NDArray[np.float64], min_distance: float) -> bool:
    """True if ``rgb`` is within ``min_distance`` of one of the paper's test tables."""
    return any(np.linalg.norm(rgb - np.array(c)) < min_distance for c in TABLE_COLOURS.values())


class DomainRandomizer:
    """Apply and undo randomisations on one world.

    Args:
        world: The world whose model is randomised.
        config: Randomisation ranges.
    """

    _FIELDS = (
        "geom_rgba",
        "geom_matid",
        "geom_size",
        "geom_pos",
        "geom_rbound",
        "geom_aabb",
        "light_diffuse",
        "light_pos",
        "light_dir",
        "light_specular",
        "light_ambient",
        "light_castshadow",
        "light_cutoff",
        "cam_pos",
        "cam_quat",
        "cam_fovy",
        "bvh_aabb",
        "body_ipos",
        "body_inertia",
    )

    def __init__(self, world: SimWorld, config: RandomizationConfig | None = None) -> None:
        self.world = world
        self.config = config or RandomizationConfig()
        m = world.model
        self._saved = {f: getattr(m, f).copy() for f in self._FIELDS}
        self._headlight = {
            k: getattr(m.vis.headlight, k).copy() for k in ("ambient", "diffuse", "specular")
        }
        self.table = m.geom("table").id
        self.cam = m.camera(CAMERA_NAME).id
        self.materials = [m.material(f"table_{t}").id for t in TABLE_TEXTURES]

    def restore(self) -> None:
        """Put every randomised field back to its compiled value."""
        m = self.world.model
        for f, v in self._saved.items():
            getattr(m, f)[:] = v
        for k, v in self._headlight.items():
            getattr(m.vis.headlight, k)[:] = v

    def _table_colour(self, rng: np.random.Generator) -> NDArray[np.float64]:
        c = self.config
        if rng.random() < c.light_table_probability:
            grey = rng.uniform(*c.light_grey)
            return np.clip(grey + rng.uniform(-c.light_tint, c.light_tint, 3), 0.0, 1.0)
        return rng.uniform(0.05, 0.95, 3)

    def _wide_lights(self, rng: np.random.Generator, r: LightRanges) -> dict[str, object]:
        """Draw generator v4's lights; return what the record keeps of them."""
        m = self.world.model
        shadows = bool(rng.random() < r.shadow_probability)
        caster = int(rng.integers(m.nlight))  # drawn either way: one stream for both
        for i in range(m.nlight):
            tint = rng.uniform(r.tint, 1.0, 3)
            m.light_diffuse[i] = rng.uniform(*r.diffuse) * tint
            m.light_specular[i] = rng.uniform(*r.specular) * tint
            m.light_ambient[i] = rng.uniform(*r.light_ambient) * tint
            pos = np.array([*rng.uniform(-r.spread, r.spread, 2), rng.uniform(*r.height)])
            target = np.array([*rng.uniform(-r.aim, r.aim, 2), 0.0])
            m.light_pos[i] = pos
            m.light_dir[i] = (target - pos) / np.linalg.norm(target - pos)
            m.light_cutoff[i] = rng.uniform(*r.cutoff)
            m.light_castshadow[i] = shadows and i == caster
        hl = m.vis.headlight
        hl.ambient[:] = rng.uniform(*r.headlight_ambient)
        hl.diffuse[:] = rng.uniform(*r.headlight_diffuse)
        hl.specular[:] = rng.uniform(*r.headlight_specular)
        return {
            "shadows": shadows,
            "shadow_light": caster if shadows else None,
            "light_diffuse": [round(float(v), 3) for v in m.light_diffuse[:, 0]],
        }

    def _scale_body(self, body: int, s: float) -> None:
        """Scale a body's midphase boxes, centre of mass and inertia (its mass stays)."""
        m = self.world.model
        first, count = m.body_bvhadr[body], m.body_bvhnum[body]
        if first >= 0:  # boxes in the body frame: centres and half-sizes scale alike
            m.bvh_aabb[first : first + count] = self._saved["bvh_aabb"][first : first + count] * s
        m.body_ipos[body] = self._saved["body_ipos"][body] * s
        m.body_inertia[body] = self._saved["body_inertia"][body] * s * s

    def apply(self, rng: np.random.Generator) -> dict[str, object]:
        """Randomise table, lights, camera and all object instances; return what was drawn.

        Object sizes change the geoms the physics sees too, so call this before placing
        and settling a layout.
        """
        self.restore()
        c = self.config
        m = self.world.model
        record: dict[str, object] = {}

        rgb = self._table_colour(rng)
        while is_test_colour(rgb, c.min_colour_distance):
            rgb = self._table_colour(rng)
        m.geom_rgba[self.table, :3] = rgb
        texture = None
        if rng.random() < c.texture_probability:
            k = int(rng.integers(len(self.materials)))
            m.geom_matid[self.table] = self.materials[k]
            texture = TABLE_TEXTURES[k]
        record["table_rgb"] = [round(float(v), 3) for v in rgb]
        record["table_texture"] = texture

        if c.lighting is None:  # the compiled lights' jitter, in its order
            for i in range(m.nlight):
                m.light_diffuse[i] = rng.uniform(*c.light_diffuse) * rng.uniform(0.9, 1.0, 3)
                m.light_pos[i] = self._saved["light_pos"][i] + rng.uniform(-1, 1, 3) * c.light_shift
            m.vis.headlight.ambient[:] = rng.uniform(*c.ambient)
        else:
            record.update(self._wide_lights(rng, c.lighting))

        m.cam_pos[self.cam] = self._saved["cam_pos"][self.cam] + np.array(
            [
                *rng.uniform(-c.camera_shift, c.camera_shift, 2),
                rng.uniform(-c.camera_height, c.camera_height),
            ]
        )
        tilt = np.zeros(4)
        axis = np.array(
            [
                *rng.uniform(-c.camera_tilt, c.camera_tilt, 2),
                rng.uniform(-c.camera_roll, c.camera_roll),
            ]
        )
        angle = float(np.linalg.norm(axis))
        mujoco.mju_axisAngle2Quat(tilt, axis / (angle or 1.0), angle)
        q = np.zeros(4)
        mujoco.mju_mulQuat(q, self._saved["cam_quat"][self.cam], tilt)
        m.cam_quat[self.cam] = q
        m.cam_fovy[self.cam] = self._saved["cam_fovy"][self.cam] + rng.uniform(
            -c.fovy_jitter, c.fovy_jitter
        )

        for name in self.world.object_names:
            geoms = self.world.object_geoms[name]
            base = self._saved["geom_rgba"][geoms, :3]
            jitter = base * rng.uniform(*c.brightness) + rng.uniform(-c.hue_jitter, c.hue_jitter, 3)
            m.geom_rgba[geoms, :3] = np.clip(jitter, 0.0, 1.0)
            s = rng.uniform(*c.size_jitter)
            for f in ("geom_size", "geom_pos", "geom_rbound", "geom_aabb"):
                getattr(m, f)[geoms] = self._saved[f][geoms] * s
            if c.rigid_scaling:
                self._scale_body(self.world.object_body[name], s)
        mujoco.mj_forward(m, self.world.data)
        return record
