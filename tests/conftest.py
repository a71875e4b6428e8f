import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pytest

from decograsp.robots.sim_ur5 import SimUR5
from decograsp.sim.world import SimWorld


@pytest.fixture(scope="session")
def world() -> SimWorld:
    """One world with every catalog class (compiling is cheap, GL contexts are not)."""
    return SimWorld()


@pytest.fixture()
def clean_world(world: SimWorld) -> SimWorld:
    world.reset()
    return world


@pytest.fixture()
def robot(clean_world: SimWorld) -> SimUR5:
    return SimUR5(clean_world)


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture(scope="module")
def local_ray():
    """A local Ray instance with 2 CPUs, shared by a module's tests that run jobs on Ray.

    The Ray backend uses an instance that is already up, so each test skips Ray's start-up;
    it stops with the module, so its daemons do not run beside the rest of the suite.
    """
    ray = pytest.importorskip("ray", reason="the cluster extra (the test extra brings it)")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()
