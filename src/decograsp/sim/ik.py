"""Damped-least-squares inverse kinematics for a site on a MuJoCo kinematic chain.

The solver works on its own ``MjData`` so that solving never disturbs the simulation. It
solves the full 6-D pose (position and orientation) of the site, which for the grasping
cell is the gripper's TCP pointing straight down at a given yaw.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from decograsp.errors import UnreachableError
from decograsp.geometry import down_rotation, tool_yaw, wrap_half_turn


@dataclass(frozen=True)
class IKResult:
    """Outcome of one IK solve.

    Attributes:
        q: Joint angles found (the best iterate even on failure), radians.
        success: Both errors are within tolerance.
        pos_error: Remaining position error of the site, metres.
        rot_error: Remaining orientation error of the site, radians.
        iterations: Iterations used.
        at_limit: Names of joints that ended at a limit.

    """

    q: NDArray[np.float64]
    success: bool
    pos_error: float
    rot_error: float
    iterations: int
    at_limit: tuple[str, ...]


class DLSSolver:
    """Damped least squares (Levenberg-Marquardt) IK on a subset of hinge joints.

    Args:
        model: Compiled model.
        joint_names: The hinge joints that the solver may move, in order.
        site_name: The site whose pose is solved for.
        damping: Damping lambda of the least-squares step; trades accuracy near
            singularities for stability.
        max_iters: Iteration cap per solve.
        pos_tol: Position tolerance, metres.
        rot_tol: Orientation tolerance, radians.

    """

    def __init__(
        self,
        model: mujoco.MjModel,
        joint_names: Sequence[str],
        site_name: str,
        *,
        damping: float = 0.02,
        max_iters: int = 200,
        pos_tol: float = 2e-4,
        rot_tol: float = math.radians(0.1),
    ) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.joint_names = tuple(joint_names)
        jids = [model.joint(n).id for n in self.joint_names]
        self.qpos_adr = np.array([model.jnt_qposadr[j] for j in jids])
        self.dof_adr = np.array([model.jnt_dofadr[j] for j in jids])
        self.lower = model.jnt_range[jids, 0].copy()
        self.upper = model.jnt_range[jids, 1].copy()
        self.site_id = model.site(site_name).id
        self.damping = damping
        self.max_iters = max_iters
        self.pos_tol = pos_tol
        self.rot_tol = rot_tol
        self._jacp = np.zeros((3, model.nv))
        self._jacr = np.zeros((3, model.nv))

    def site_pose(self, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Forward kinematics: the site's world position and quaternion at joints ``q``."""
        self._set(q)
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, self.data.site_xmat[self.site_id])
        return self.data.site_xpos[self.site_id].copy(), quat

    def _set(self, q: NDArray[np.float64]) -> None:
        self.data.qpos[self.qpos_adr] = q
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)

    def _error(
        self, target_pos: NDArray[np.float64], target_quat: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        err = np.empty(6)
        err[:3] = target_pos - self.data.site_xpos[self.site_id]
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, self.data.site_xmat[self.site_id])
        local = np.zeros(3)
        mujoco.mju_subQuat(local, target_quat, quat)  # in the site's frame
        err[3:] = self.data.site_xmat[self.site_id].reshape(3, 3) @ local
        return err

    def solve(
        self,
        target_pos: NDArray[np.float64],
        target_quat: NDArray[np.float64],
        q_init: NDArray[np.float64],
    ) -> IKResult:
        """Solve for joint angles that put the site at ``target_pos`` / ``target_quat``.

        The iterate is clipped to the joint limits at every step, so the answer always
        respects them; when the target needs a joint beyond its limit, the solve fails and
        names the joint in ``at_limit``.
        """
        q = np.clip(np.asarray(q_init, dtype=np.float64).copy(), self.lower, self.upper)
        lam2 = self.damping**2
        err = np.zeros(6)
        it = 0
        for it in range(1, self.max_iters + 1):  # noqa: B007 - reported below
            self._set(q)
            err = self._error(target_pos, target_quat)
            if np.linalg.norm(err[:3]) < self.pos_tol and np.linalg.norm(err[3:]) < self.rot_tol:
                break
            mujoco.mj_jacSite(self.model, self.data, self._jacp, self._jacr, self.site_id)
            jac = np.vstack([self._jacp[:, self.dof_adr], self._jacr[:, self.dof_adr]])
            dq = jac.T @ np.linalg.solve(jac @ jac.T + lam2 * np.eye(6), err)
            # Cap the step: the linearisation only holds for small joint moves.
            scale = max(1.0, np.abs(dq).max() / 0.3)
            q = np.clip(q + dq / scale, self.lower, self.upper)
        else:
            self._set(q)
            err = self._error(target_pos, target_quat)
        pos_err = float(np.linalg.norm(err[:3]))
        rot_err = float(np.linalg.norm(err[3:]))
        eps = 1e-6
        at_limit = tuple(
            n
            for n, qi, lo, hi in zip(self.joint_names, q, self.lower, self.upper, strict=True)
            if qi <= lo + eps or qi >= hi - eps
        )
        return IKResult(
            q=q,
            success=pos_err < self.pos_tol and rot_err < self.rot_tol,
            pos_error=pos_err,
            rot_error=rot_err,
            iterations=it,
            at_limit=at_limit,
        )


def down_quat(yaw: float) -> NDArray[np.float64]:
    """Orientation of a tool pointing straight down with its jaw faces at ``yaw``.

    Tool frame: z along the approach (world -z), y along the jaw faces at angle ``yaw`` in
    the table plane, x = y cross z the closing direction.
    """
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, down_rotation(yaw).reshape(-1))
    return quat


def solve_down(
    ik: DLSSolver, pos: NDArray[np.float64], yaw: float, seeds: Sequence[NDArray[np.float64]]
) -> NDArray[np.float64]:
    """Joint angles that put the site at ``pos``, pointing down, the jaws at ``yaw``.

    The jaws are symmetric under a half turn: ``yaw`` is met the way nearer the first
    seed's wrist angle. Each seed is tried in turn.

    Raises:
        UnreachableError: no seed gives a solution within tolerance and joint limits.
    """
    ik.site_pose(seeds[0])
    seed_yaw = tool_yaw(ik.data.site_xmat[ik.site_id])
    yaw = seed_yaw + wrap_half_turn(yaw - seed_yaw)
    best = None
    for seed in seeds:
        res = ik.solve(pos, down_quat(yaw), seed)
        if res.success:
            return res.q
        if best is None or res.pos_error < best.pos_error:
            best = res
    assert best is not None
    where = f" (joints at limit: {', '.join(best.at_limit)})" if best.at_limit else ""
    raise UnreachableError(
        f"target ({pos[0]:.3f}, {pos[1]:.3f}, {pos[2]:.3f}) m, yaw "
        f"{math.degrees(yaw):.1f} deg is out of reach: best IK error "
        f"{best.pos_error * 1000:.1f} mm / {math.degrees(best.rot_error):.2f} deg{where}"
    )
