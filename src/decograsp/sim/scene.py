"""The simulated grasping cell, built in code with ``mujoco.MjSpec``.

World frame = table frame: origin at the centre of the table top, x right, y away from the
robot, z up. The UR5 stands on the near edge of the table; the overhead camera hangs 1.0 m
above the table centre looking straight down (like the paper's RealSense), so image u runs
along +x and image v along -y.

One model holds one instance of every class in the scene's *roster*. Layouts place a subset
on the table and park the rest out of sight under the table, so changing layouts never
recompiles the model or the renderer.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from decograsp.errors import ConfigError
from decograsp.objects.catalog import CATALOG, ObjectClass, Part, get_class
from decograsp.sim.gripper import add_rg2
from decograsp.sim.ur5 import add_ur5

if TYPE_CHECKING:
    from decograsp.objects.board import MarkerBoard

TABLE_COLOURS: dict[str, tuple[float, float, float]] = {
    "white": (0.92, 0.92, 0.90),
    "brown": (0.52, 0.36, 0.22),
    "green": (0.24, 0.50, 0.30),
}
TABLE_HALF_SIZE = (0.60, 0.55)  # half extents of the table top along x, y (m)
# Object footprints must lie inside this square (table frame, metres): the camera sees it
# whole and the arm reaches all of it.
REGION = 0.28
TABLE_THICKNESS = 0.04
TABLE_HEIGHT = 0.75  # table top above the floor (m)
ROBOT_BASE_POS = (0.0, -0.42, 0.0)
# The base frame's x axis points at the robot's back (world -y): the arm reaches along +y.
ROBOT_BASE_YAW = -math.pi / 2
CAMERA_HEIGHT = 1.0
CAMERA_FOVY_DEG = 36.0  # at 1 m this sees +-0.325 m: the workspace plus a margin
CAMERA_NAME = "overhead"
# The tray's rim bounds the workspace where the camera's view meets the table: nothing
# pushed by a grasp can leave the view, and the rim itself stays outside the image (its
# inner face, at the view's edge at table height, is seen edge-on; its top is farther out
# than the view at that height).
TRAY_INNER = CAMERA_HEIGHT * math.tan(math.radians(CAMERA_FOVY_DEG / 2)) + 0.002
TRAY_RIM_HEIGHT = 0.04
TRAY_RIM_THICKNESS = 0.01
PARK_ORIGIN = (-3.0, 3.0)  # parked objects float in a row from here, far out of view (m)

_SHAPES = {
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    "ellipsoid": mujoco.mjtGeom.mjGEOM_ELLIPSOID,
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
}
# Sliding, torsional and rolling friction of household objects on a table; condim 6 makes
# the rolling term act, so round fruit stop instead of rolling off the table.
OBJECT_FRICTION = (0.9, 0.01, 0.002)


def parse_colour(colour: str | Sequence[float]) -> tuple[float, float, float]:
    """Turn a named table colour or an RGB triple in [0, 1] into an RGB triple.

    Raises:
        ConfigError: for an unknown name or an invalid triple.

    """
    values: Sequence[str | float] = colour
    if isinstance(colour, str):
        if colour in TABLE_COLOURS:
            return TABLE_COLOURS[colour]
        values = colour.split(",")
        if len(values) != 3:
            names = ", ".join(TABLE_COLOURS)
            raise ConfigError(f"unknown colour {colour!r}: use {names} or 'r,g,b' in [0, 1]")
    try:
        rgb = [float(c) for c in values]
    except (TypeError, ValueError):
        raise ConfigError(f"invalid colour {colour!r}: expected three numbers in [0, 1]") from None
    if len(rgb) != 3 or not all(math.isfinite(c) and 0.0 <= c <= 1.0 for c in rgb):
        raise ConfigError(f"invalid colour {colour!r}: expected three numbers in [0, 1]")
    return (rgb[0], rgb[1], rgb[2])


@dataclass(frozen=True)
class SceneConfig:
    """Everything that shapes the compiled model.

    Attributes:
        background: Table surface colour: ``white``, ``brown``, ``green`` or an RGB triple.
        width: Camera image width in pixels.
        height: Camera image height in pixels.
        roster: Class of each object instance in the model (default: every catalog class
            once). Instances are named after their class, with ``_1``, ``_2``... for repeats.
        timestep: Physics time step, seconds.
        shadows: Render shadows (slower on a software renderer).
        board: A printed calibration marker board lying on the table (visual only), as
            ``decograsp calibrate --sim`` sees it; ``None`` for every other use.
        tray: A rim around the camera's view of the table (``TRAY_INNER``), which keeps
            pushed objects in view; outside the image, so renders do not change.

    """

    background: str | tuple[float, float, float] = "white"
    width: int = 600
    height: int = 600
    roster: tuple[str, ...] = field(default_factory=lambda: tuple(CATALOG))
    timestep: float = 0.002
    shadows: bool = False
    board: MarkerBoard | None = None
    tray: bool = False

    def __post_init__(self) -> None:
        parse_colour(self.background)
        for name in self.roster:
            get_class(name)
        if not (16 <= self.width <= 4096 and 16 <= self.height <= 4096):
            raise ConfigError(f"image size {self.width}x{self.height} outside 16..4096 px")
        if not (0.0 < self.timestep <= 0.01):
            raise ConfigError(f"timestep {self.timestep} s outside (0, 0.01]")

    def instance_names(self) -> tuple[str, ...]:
        """Unique instance names for the roster, in roster order."""
        seen: dict[str, int] = {}
        names = []
        for cls in self.roster:
            k = seen.get(cls, 0)
            names.append(cls if k == 0 else f"{cls}_{k}")
            seen[cls] = k + 1
        return tuple(names)


def _euler_to_quat(euler: tuple[float, float, float]) -> list[float]:
    quat = np.zeros(4)
    mujoco.mju_euler2Quat(quat, np.asarray(euler, dtype=np.float64), "xyz")
    return quat.tolist()


def _add_part(
    body: mujoco.MjsBody, part: Part, rgba: tuple[float, ...], mass: float, name: str
) -> None:
    g = body.add_geom(name=name, type=_SHAPES[part.shape])
    g.size = [*part.size, 0.0, 0.0, 0.0][:3]
    g.pos = list(part.pos)
    g.quat = _euler_to_quat(part.euler)
    g.rgba = list(part.rgba or rgba)
    g.mass = mass
    g.friction = list(OBJECT_FRICTION)
    g.condim = 6
    g.contype = 1
    g.conaffinity = 1


def add_object(spec: mujoco.MjSpec, cls: ObjectClass, name: str, park_slot: int) -> mujoco.MjsBody:
    """Add one free object instance of ``cls``, parked in its slot under the table."""
    body = spec.worldbody.add_body(name=name, pos=park_position(park_slot))
    body.add_freejoint(name=f"{name}_free")
    total = sum(p.volume() for p in cls.parts)
    for k, part in enumerate(cls.parts):
        _add_part(body, part, cls.rgba, cls.mass * part.volume() / total, f"{name}_g{k}")
    return body


# Grey-scale table textures for domain randomisation; the randomiser tints them with the
# material colour. The plain table (no material) is what the experiments use.
TABLE_TEXTURES: tuple[str, ...] = ("checker", "fine_checker", "gradient", "speckle", "grain")


def _grain_texture(size: int = 256) -> bytes:
    """Wood-like grain: fixed-seed stripes with noise (grey levels, RGB bytes)."""
    rng = np.random.default_rng(0)
    y = np.arange(size)[:, None]
    x = np.arange(size)[None, :]
    wobble = 6.0 * np.sin(x / 23.0) + rng.normal(0.0, 1.0, (size, size)).cumsum(axis=1) * 0.05
    value = 0.75 + 0.2 * np.sin((y + wobble) / 3.5) * np.sin((y + wobble) / 11.0)
    grey = np.clip(value + rng.normal(0.0, 0.03, (size, size)), 0, 1)
    return (np.repeat(grey[..., None], 3, axis=2) * 255).astype(np.uint8).tobytes()


def add_table_materials(spec: mujoco.MjSpec) -> None:
    """Add the textured table materials ``table_<texture>`` (unused until randomised)."""
    builtins = {
        "checker": (mujoco.mjtBuiltin.mjBUILTIN_CHECKER, 2.0),
        "fine_checker": (mujoco.mjtBuiltin.mjBUILTIN_CHECKER, 12.0),
        "gradient": (mujoco.mjtBuiltin.mjBUILTIN_GRADIENT, 1.0),
        "speckle": (mujoco.mjtBuiltin.mjBUILTIN_FLAT, 3.0),
    }
    for name in TABLE_TEXTURES:
        tex = spec.add_texture(name=f"tex_{name}", type=mujoco.mjtTexture.mjTEXTURE_2D)
        repeat = 1.0
        if name == "grain":
            tex.width = tex.height = 256
            tex.nchannel = 3
            tex.data = _grain_texture(256)
            repeat = 2.0
        else:
            builtin, repeat = builtins[name]
            tex.builtin = builtin
            tex.width = tex.height = 128
            tex.rgb1 = [1.0, 1.0, 1.0]
            tex.rgb2 = [0.72, 0.72, 0.72]
            if name == "speckle":
                tex.mark = mujoco.mjtMark.mjMARK_RANDOM
                tex.random = 0.08
                tex.markrgb = [0.5, 0.5, 0.5]
        mat = spec.add_material(name=f"table_{name}")
        mat.textures[int(mujoco.mjtTextureRole.mjTEXROLE_RGB)] = f"tex_{name}"
        mat.texrepeat = [repeat, repeat]
        mat.texuniform = True


BOARD_TEXTURE_PX_PER_M = 2000.0  # 2 px per mm: well above the camera's ~1 mm per pixel


def add_board_sheet(spec: mujoco.MjSpec, board: MarkerBoard) -> None:
    """The printed marker board lying on the table: a textured, contact-free plane."""
    sheet = board.image(BOARD_TEXTURE_PX_PER_M)
    rgb = np.repeat(sheet[:, :, None], 3, axis=2)
    tex = spec.add_texture(name="tex_marker_board", type=mujoco.mjtTexture.mjTEXTURE_2D)
    tex.width, tex.height, tex.nchannel = rgb.shape[1], rgb.shape[0], 3
    tex.data = rgb.tobytes()
    mat = spec.add_material(name="marker_board")
    mat.textures[int(mujoco.mjtTextureRole.mjTEXROLE_RGB)] = "tex_marker_board"
    mat.texrepeat = [1.0, 1.0]
    mat.texuniform = False
    w, h = board.sheet_size()
    geom = spec.worldbody.add_geom(name="marker_board", type=mujoco.mjtGeom.mjGEOM_PLANE)
    geom.size = [w / 2, h / 2, 0.001]
    geom.pos = [board.centre[0], board.centre[1], 0.0002]  # paper thickness above the top
    geom.material = "marker_board"
    geom.contype = geom.conaffinity = 0


def park_position(slot: int) -> list[float]:
    """Position of a parked object: a row below the table top, far from the camera."""
    return [PARK_ORIGIN[0] + 0.4 * slot, PARK_ORIGIN[1], -TABLE_HEIGHT / 2]


def add_tray(world: mujoco.MjsBody, rgba: Sequence[float]) -> None:
    """Four rim walls around the camera's view (``TRAY_INNER``), as the table coloured."""
    half = TRAY_INNER + TRAY_RIM_THICKNESS / 2
    length = TRAY_INNER + TRAY_RIM_THICKNESS
    for name, pos, size in (
        ("tray_px", (half, 0.0), (TRAY_RIM_THICKNESS / 2, length)),
        ("tray_nx", (-half, 0.0), (TRAY_RIM_THICKNESS / 2, length)),
        ("tray_py", (0.0, half), (length, TRAY_RIM_THICKNESS / 2)),
        ("tray_ny", (0.0, -half), (length, TRAY_RIM_THICKNESS / 2)),
    ):
        rim = world.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX)
        rim.size = [size[0], size[1], TRAY_RIM_HEIGHT / 2]
        rim.pos = [pos[0], pos[1], TRAY_RIM_HEIGHT / 2]
        rim.rgba = list(rgba)
        rim.friction = [0.6, 0.005, 0.0001]


def build_spec(config: SceneConfig) -> mujoco.MjSpec:
    """Build the specification of the whole cell for ``config``."""
    spec = mujoco.MjSpec()
    spec.modelname = "decograsp_cell"
    spec.compiler.degree = False  # every angle in this code base is in radians
    spec.option.timestep = config.timestep
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0  # stiffer friction: grasped objects do not creep
    spec.option.noslip_iterations = 2
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.visual.global_.offwidth = max(config.width, 640)
    spec.visual.global_.offheight = max(config.height, 640)
    spec.visual.quality.shadowsize = 2048 if config.shadows else 0
    spec.visual.headlight.ambient = [0.25, 0.25, 0.25]
    spec.visual.headlight.diffuse = [0.35, 0.35, 0.35]
    spec.visual.headlight.specular = [0.0, 0.0, 0.0]

    add_table_materials(spec)
    world = spec.worldbody
    floor = world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE)
    floor.size = [6.0, 6.0, 0.1]
    floor.pos = [0.0, 0.0, -TABLE_HEIGHT]
    floor.rgba = [0.35, 0.35, 0.38, 1.0]
    table = world.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX)
    table.size = [TABLE_HALF_SIZE[0], TABLE_HALF_SIZE[1], TABLE_THICKNESS / 2]
    table.pos = [0.0, 0.0, -TABLE_THICKNESS / 2]
    table.rgba = [*parse_colour(config.background), 1.0]
    table.friction = [0.6, 0.005, 0.0001]
    for sx in (-1, 1):
        for sy in (-1, 1):
            leg = world.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX)
            leg.size = [0.03, 0.03, (TABLE_HEIGHT - TABLE_THICKNESS) / 2]
            leg.pos = [
                sx * (TABLE_HALF_SIZE[0] - 0.05),
                sy * (TABLE_HALF_SIZE[1] - 0.05),
                -(TABLE_HEIGHT + TABLE_THICKNESS) / 2,
            ]
            leg.rgba = [0.3, 0.3, 0.3, 1.0]

    if config.tray:
        add_tray(world, table.rgba)

    for k, pos in enumerate(((0.0, 0.0, 2.0), (-0.8, -0.6, 1.8), (0.8, 0.6, 1.8))):
        light = world.add_light(name=f"light{k}", pos=list(pos))
        light.dir = (-np.asarray(pos) / np.linalg.norm(pos)).tolist()
        light.diffuse = [0.55, 0.55, 0.55] if k == 0 else [0.25, 0.25, 0.25]
        light.specular = [0.1, 0.1, 0.1]
        light.castshadow = config.shadows and k == 0

    cam = world.add_camera(name=CAMERA_NAME, pos=[0.0, 0.0, CAMERA_HEIGHT])
    cam.fovy = CAMERA_FOVY_DEG
    # Identity orientation: MuJoCo cameras look along their -z, with +y up in the image.

    if config.board is not None:
        add_board_sheet(spec, config.board)

    flange = add_ur5(spec, ROBOT_BASE_POS, ROBOT_BASE_YAW)
    add_rg2(spec, flange)

    for slot, (name, cls_name) in enumerate(
        zip(config.instance_names(), config.roster, strict=True)
    ):
        add_object(spec, get_class(cls_name), name, slot)
    return spec
