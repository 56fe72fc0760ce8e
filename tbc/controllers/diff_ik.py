"""Fast differential inverse kinematics on MuJoCo (numpy), and the constrained YuMi command helper.

:class:`DifferentialIK` maps desired site positions (and orientations) of one or more arms to joint
position targets with one damped-least-squares step per call from the current state, using
:func:`mujoco.mj_jacSite`. It is meant to run inside environment steps (about 10-20 us per arm, see
the report in the module tests), in a closed loop with the model's position servos: call it once per
control period, write the result to the arm actuators' ``ctrl``, step the physics.

The constrained YuMi (the student in the transfer experiments) keeps both grippers pointing straight
down with their finger slide axis along world y, side by side along y; :func:`constrained_gripper_targets`
turns a grasp centre and a gripper distance into the two gripper-centre targets and
:data:`CONSTRAINED_QUAT` holds the fixed orientations. With that orientation the outer faces of the
(closed or open) finger pads face each other, so a 5 cm box is squeezed between the two grippers.

Example:
    >>> import mujoco
    >>> from tbc.envs.yumi_model import build_yumi_spec, set_ready_pose
    >>> from tbc.controllers.diff_ik import make_yumi_ik
    >>> model = build_yumi_spec().compile()
    >>> data = mujoco.MjData(model)
    >>> set_ready_pose(model, data)
    >>> mujoco.mj_forward(model, data)
    >>> ik = make_yumi_ik(model)
    >>> q = ik.solve(data, [[0.1, 0.1, 0.1], [0.1, -0.1, 0.1]])
    >>> q.shape
    (2, 7)
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from tbc.envs.yumi_model import ARM_JOINTS, ARMS, GRIPPER_SITES, READY_QPOS

__all__ = [
    "DifferentialIK",
    "CONSTRAINED_QUAT",
    "GAP_RANGE",
    "constrained_gripper_targets",
    "make_yumi_ik",
]

# Gripper frame axes in world (columns x, y, z): pointing down (z_g = -z), slide axis along world y.
# Left: x_g = -y_w; right: x_g = +y_w (each the wrist rotation closest to the ready configuration).
_R_LEFT = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
_R_RIGHT = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def _mat2quat(mat: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(mat, dtype=float).reshape(9))
    return quat


CONSTRAINED_QUAT: dict[str, tuple[float, ...]] = {
    "l": tuple(float(v) for v in _mat2quat(_R_LEFT)),
    "r": tuple(float(v) for v in _mat2quat(_R_RIGHT)),
}
"""Fixed gripper orientations (w, x, y, z) of the constrained YuMi: pointing down, finger slide axis along y."""

GAP_RANGE: tuple[float, float] = (0.05, 0.20)
"""Gripper-centre distance range of the constrained YuMi [m]."""


def constrained_gripper_targets(grasp_centre: Sequence[float] | np.ndarray, gap: float) -> tuple[np.ndarray, np.ndarray]:
    """Left/right gripper-centre targets for a grasp centre and a gripper distance, aligned along world y.

    The left arm is on the +y side: ``left = centre + (0, gap/2, 0)``, ``right = centre - (0, gap/2, 0)``.
    Use them with :data:`CONSTRAINED_QUAT` as fixed orientations.

    Args:
        grasp_centre: Mean of the two gripper centres, shape ``(3,)``.
        gap: Distance between the gripper centres [m], must be finite and non-negative (the
            constrained env uses :data:`GAP_RANGE`).

    Returns:
        ``(left, right)`` target positions, each of shape ``(3,)``.

    Raises:
        ValueError: If ``grasp_centre`` is not 3 finite numbers or ``gap`` is negative or not finite.

    Example:
        >>> from tbc.controllers.diff_ik import constrained_gripper_targets
        >>> left, right = constrained_gripper_targets([0.1, 0.0, 0.05], 0.1)
        >>> left.tolist(), right.tolist()
        ([0.1, 0.05, 0.05], [0.1, -0.05, 0.05])
    """
    centre = np.asarray(grasp_centre, dtype=float)
    if centre.shape != (3,) or not np.all(np.isfinite(centre)):
        raise ValueError(f"grasp_centre must be 3 finite numbers, got {grasp_centre!r}")
    gap = float(gap)
    if not np.isfinite(gap) or gap < 0:
        raise ValueError(f"gap must be a finite non-negative distance in metres, got {gap!r}")
    offset = np.array([0.0, 0.5 * gap, 0.0])
    return centre + offset, centre - offset


class DifferentialIK:
    """Damped-least-squares differential IK from site pose targets to joint position targets.

    Each call takes one DLS step per arm from the state in ``data``:
    ``dq = J^T (J J^T + damping^2 I)^-1 e`` with ``e`` the (clipped) position error and, when an
    orientation is set, the rotation error (weighted by ``rot_weight``); plus an optional nullspace pull
    ``(I - J^+ J) * nullspace_gain * (rest - q)``; the result ``q + dq`` is clipped to the joint limits.
    ``data`` must hold current kinematics (as after :func:`mujoco.mj_step` or :func:`mujoco.mj_forward`).

    Args:
        model: Compiled MuJoCo model.
        site_names: One site per arm (the controlled point).
        joint_names: One list of hinge/slide joint names per arm (the joints that move that site).
        damping: DLS damping ``lambda`` (> 0).
        orientation: Optional fixed desired orientation per arm, quaternions (w, x, y, z); ``None``
            controls positions only (7-DoF arms then use the nullspace for the rest).
        rot_weight: Weight of the rotation error [m/rad] relative to the position error.
        nullspace_gain: Gain of the pull toward ``rest_qpos`` in the Jacobian's nullspace (0 disables).
        rest_qpos: Rest configuration per arm for the nullspace pull (default: the current
            configuration at construction is not used; pass one when ``nullspace_gain > 0``).
        max_pos_step: Clip of the position error per call [m] (``None``: no clip). With a 0.01 s control
            period, 0.015 m bounds the commanded TCP speed near the real YuMi's 1.5 m/s.
        max_rot_step: Clip of the rotation error per call [rad] (``None``: no clip).
        max_joint_step: Clip of ``max |dq|`` per call [rad] (scalar or per joint; the step is scaled, its
            direction kept; ``None``: no clip).

    Raises:
        ValueError: On unknown names, mismatched lengths, or non-positive damping.

    Example:
        >>> import mujoco
        >>> from tbc.envs.yumi_model import build_yumi_spec, set_ready_pose, ARM_JOINTS
        >>> from tbc.controllers.diff_ik import DifferentialIK
        >>> model = build_yumi_spec().compile()
        >>> data = mujoco.MjData(model)
        >>> set_ready_pose(model, data)
        >>> mujoco.mj_forward(model, data)
        >>> ik = DifferentialIK(model, ["gripper_l_center"], [ARM_JOINTS["l"]])
        >>> q = ik.solve(data, [[0.12, 0.1, 0.19]])
        >>> q.shape
        (1, 7)
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        site_names: Sequence[str],
        joint_names: Sequence[Sequence[str]],
        damping: float = 0.05,
        orientation: Sequence[Sequence[float]] | None = None,
        rot_weight: float = 0.2,
        nullspace_gain: float = 0.0,
        rest_qpos: Sequence[Sequence[float]] | None = None,
        max_pos_step: float | None = 0.015,
        max_rot_step: float | None = 0.1,
        max_joint_step: float | Sequence[float] | None = None,
    ) -> None:
        if isinstance(site_names, str) or len(site_names) == 0:
            raise ValueError(f"site_names must be a non-empty sequence of site names, got {site_names!r}")
        if len(joint_names) != len(site_names):
            raise ValueError(f"joint_names needs one list per site ({len(site_names)}), got {len(joint_names)}")
        if not damping > 0:
            raise ValueError(f"damping must be > 0, got {damping!r}")
        self.model = model
        self.n_arms = len(site_names)
        self.damping = float(damping)
        self.rot_weight = float(rot_weight)
        self.nullspace_gain = float(nullspace_gain)
        self.max_pos_step = max_pos_step
        self.max_rot_step = max_rot_step
        self._site_ids: list[int] = []
        self._dofs: list[np.ndarray] = []
        self._qadr: list[np.ndarray] = []
        self._lo: list[np.ndarray] = []
        self._hi: list[np.ndarray] = []
        for site, joints in zip(site_names, joint_names, strict=True):
            sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
            if sid < 0:
                raise ValueError(f"model has no site named {site!r}")
            self._site_ids.append(sid)
            if isinstance(joints, str) or len(joints) == 0:
                raise ValueError(f"each entry of joint_names must be a list of joint names, got {joints!r}")
            jids = []
            for name in joints:
                jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
                if jid < 0:
                    raise ValueError(f"model has no joint named {name!r}")
                if model.jnt_type[jid] not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
                    raise ValueError(f"joint {name!r} must be a hinge or slide joint")
                jids.append(jid)
            jids_a = np.asarray(jids)
            self._dofs.append(model.jnt_dofadr[jids_a].copy())
            self._qadr.append(model.jnt_qposadr[jids_a].copy())
            limited = model.jnt_limited[jids_a].astype(bool)
            self._lo.append(np.where(limited, model.jnt_range[jids_a, 0], -np.inf))
            self._hi.append(np.where(limited, model.jnt_range[jids_a, 1], np.inf))
        self.n_joints = [len(d) for d in self._dofs]

        self.orientation: list[np.ndarray] | None = None
        if orientation is not None:
            self.orientation = [self._check_quat(q, f"orientation[{i}]") for i, q in enumerate(self._per_arm(orientation, 4, "orientation"))]
        self.rest_qpos: list[np.ndarray] | None = None
        if rest_qpos is not None:
            if len(rest_qpos) != self.n_arms:
                raise ValueError(f"rest_qpos needs one configuration per arm ({self.n_arms}), got {len(rest_qpos)}")
            self.rest_qpos = []
            for i, q in enumerate(rest_qpos):
                q = np.asarray(q, dtype=float)
                if q.shape != (self.n_joints[i],):
                    raise ValueError(f"rest_qpos[{i}] must have {self.n_joints[i]} values, got shape {q.shape}")
                self.rest_qpos.append(q)
        elif self.nullspace_gain != 0.0:
            raise ValueError("nullspace_gain > 0 needs rest_qpos")
        self._max_dq: list[np.ndarray | None] = []
        for n in self.n_joints:
            if max_joint_step is None:
                self._max_dq.append(None)
            else:
                step = np.broadcast_to(np.asarray(max_joint_step, dtype=float), (n,)).copy()
                if np.any(step <= 0):
                    raise ValueError(f"max_joint_step must be > 0, got {max_joint_step!r}")
                self._max_dq.append(step)
        self._jacp = np.zeros((3, model.nv))
        self._jacr = np.zeros((3, model.nv))
        self._eye6 = np.eye(6) * self.damping**2
        self._eye3 = np.eye(3) * self.damping**2
        self._scratch: mujoco.MjData | None = None

    def _per_arm(self, values: Sequence[Sequence[float]] | np.ndarray, width: int, what: str) -> np.ndarray:
        arr = np.asarray(values, dtype=float)
        if arr.shape == (width,) and self.n_arms == 1:
            arr = arr[None]
        if arr.shape != (self.n_arms, width):
            raise ValueError(f"{what} must have shape ({self.n_arms}, {width}), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{what} must be finite, got {values!r}")
        return arr

    @staticmethod
    def _check_quat(q: np.ndarray, what: str) -> np.ndarray:
        norm = float(np.linalg.norm(q))
        if norm < 1e-9:
            raise ValueError(f"{what} must be a non-zero quaternion (w, x, y, z), got {q!r}")
        quat = q / norm
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, quat)
        return mat.reshape(3, 3)

    def _step(self, data: mujoco.MjData, i: int, target: np.ndarray, rot: np.ndarray | None) -> np.ndarray:
        sid, dofs, qadr = self._site_ids[i], self._dofs[i], self._qadr[i]
        err = target - data.site_xpos[sid]
        if self.max_pos_step is not None:
            n = np.sqrt(err @ err)
            if n > self.max_pos_step:
                err *= self.max_pos_step / n
        mujoco.mj_jacSite(self.model, data, self._jacp, self._jacr, sid)
        if rot is None:
            jac = self._jacp[:, dofs]
            reg = self._eye3
        else:
            cur = data.site_xmat[sid].reshape(3, 3)
            werr = 0.5 * np.cross(cur.T, rot.T).sum(axis=0)  # small-angle rotation error (world frame)
            if self.max_rot_step is not None:
                n = np.sqrt(werr @ werr)
                if n > self.max_rot_step:
                    werr *= self.max_rot_step / n
            w = self.rot_weight
            jac = np.concatenate((self._jacp[:, dofs], w * self._jacr[:, dofs]))
            err = np.concatenate((err, w * werr))
            reg = self._eye6
        q = data.qpos[qadr]
        if self.nullspace_gain != 0.0 and self.rest_qpos is not None:
            sol = np.linalg.solve(jac @ jac.T + reg, np.column_stack((err, jac)))
            dq = jac.T @ sol[:, 0]
            pull = self.nullspace_gain * (self.rest_qpos[i] - q)
            dq += pull - jac.T @ (sol[:, 1:] @ pull)
        else:
            dq = jac.T @ np.linalg.solve(jac @ jac.T + reg, err)
        max_dq = self._max_dq[i]
        if max_dq is not None:
            ratio = np.max(np.abs(dq) / max_dq)
            if ratio > 1.0:
                dq /= ratio
        return np.clip(q + dq, self._lo[i], self._hi[i])

    def solve(
        self,
        data: mujoco.MjData,
        target_pos: Sequence[Sequence[float]] | np.ndarray,
        target_quat: Sequence[Sequence[float]] | np.ndarray | None = None,
        iterations: int = 1,
    ) -> np.ndarray:
        """Joint position targets that move each site toward its target.

        Args:
            data: MuJoCo data with current kinematics; not modified.
            target_pos: Desired site positions, shape ``(n_arms, 3)`` (or ``(3,)`` for one arm).
            target_quat: Desired orientations (w, x, y, z), shape ``(n_arms, 4)``; default the fixed
                ``orientation`` given at construction (or position-only when that is ``None``).
            iterations: DLS iterations. 1 (default) is one step from the current state, for use in a
                servo loop; more iterate kinematically on an internal copy (with the per-call clips
                applied per iteration), for a converged IK solution.

        Returns:
            Joint position targets, shape ``(n_arms, n_joints)`` (float64; ragged arms are not
            supported in one array, so all arms must have the same number of joints).

        Raises:
            ValueError: On wrong shapes, non-finite values, or ``iterations < 1``.

        Example:
            >>> import mujoco
            >>> from tbc.envs.yumi_model import build_yumi_spec, set_ready_pose
            >>> from tbc.controllers.diff_ik import make_yumi_ik
            >>> model = build_yumi_spec().compile()
            >>> data = mujoco.MjData(model)
            >>> set_ready_pose(model, data)
            >>> mujoco.mj_forward(model, data)
            >>> ik = make_yumi_ik(model, orientation=None)
            >>> q = ik.solve(data, [[0.1, 0.15, 0.1], [0.1, -0.15, 0.1]], iterations=50)
            >>> bool(abs(q[0] - data.qpos[:7]).max() > 0.01)
            True
        """
        targets = self._per_arm(target_pos, 3, "target_pos")
        if target_quat is None:
            rots = self.orientation
        else:
            quats = self._per_arm(target_quat, 4, "target_quat")
            rots = [self._check_quat(q, f"target_quat[{i}]") for i, q in enumerate(quats)]
        if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
            raise ValueError(f"iterations must be a positive int, got {iterations!r}")
        if iterations == 1:
            return np.stack([self._step(data, i, targets[i], None if rots is None else rots[i]) for i in range(self.n_arms)])
        if self._scratch is None:
            self._scratch = mujoco.MjData(self.model)
        work = self._scratch
        work.qpos[:] = data.qpos
        out = np.empty((self.n_arms, max(self.n_joints)))
        for _ in range(iterations):
            mujoco.mj_kinematics(self.model, work)
            mujoco.mj_comPos(self.model, work)
            for i in range(self.n_arms):
                out[i] = self._step(work, i, targets[i], None if rots is None else rots[i])
                work.qpos[self._qadr[i]] = out[i]
        return out

    def site_pose(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Current site positions ``(n_arms, 3)`` and rotation matrices ``(n_arms, 3, 3)`` in ``data``.

        Example:
            >>> import mujoco
            >>> from tbc.envs.yumi_model import build_yumi_spec
            >>> from tbc.controllers.diff_ik import make_yumi_ik
            >>> model = build_yumi_spec().compile()
            >>> data = mujoco.MjData(model)
            >>> mujoco.mj_forward(model, data)
            >>> pos, mat = make_yumi_ik(model).site_pose(data)
            >>> pos.shape, mat.shape
            ((2, 3), (2, 3, 3))
        """
        ids = self._site_ids
        return data.site_xpos[ids].copy(), data.site_xmat[ids].reshape(-1, 3, 3).copy()


def make_yumi_ik(
    model: mujoco.MjModel,
    arms: Sequence[str] = ARMS,
    orientation: dict[str, Sequence[float]] | None | str = "constrained",
    nullspace_gain: float = 0.05,
    **kwargs: object,
) -> DifferentialIK:
    """A :class:`DifferentialIK` for YuMi gripper centres, arms in the given order.

    Args:
        model: Compiled model from :func:`tbc.envs.yumi_model.build_yumi_spec`.
        arms: Which arms, in output order (``"l"``, ``"r"``).
        orientation: ``"constrained"`` (default, :data:`CONSTRAINED_QUAT`), a dict arm -> quaternion, or
            ``None`` for position-only control.
        nullspace_gain: Pull toward :data:`~tbc.envs.yumi_model.READY_QPOS` in the nullspace.
        **kwargs: Passed on to :class:`DifferentialIK` (``damping``, ``max_pos_step``, ...).

    Returns:
        The controller; ``solve(data, targets)`` with targets of shape ``(len(arms), 3)``.

    Raises:
        ValueError: On an unknown arm or orientation.

    Example:
        >>> from tbc.envs.yumi_model import build_yumi_spec
        >>> from tbc.controllers.diff_ik import make_yumi_ik
        >>> make_yumi_ik(build_yumi_spec().compile(), arms=("r",)).n_arms
        1
    """
    arms = tuple(arms)
    for a in arms:
        if a not in ARMS:
            raise ValueError(f"arm must be one of {ARMS}, got {a!r}")
    if isinstance(orientation, str):
        if orientation != "constrained":
            raise ValueError(f"orientation must be 'constrained', a dict or None, got {orientation!r}")
        orientation = CONSTRAINED_QUAT
    quats = None if orientation is None else [orientation[a] for a in arms]
    return DifferentialIK(
        model,
        [GRIPPER_SITES[a] for a in arms],
        [ARM_JOINTS[a] for a in arms],
        orientation=quats,
        nullspace_gain=nullspace_gain,
        rest_qpos=[READY_QPOS[a] for a in arms],
        **kwargs,  # type: ignore[arg-type]
    )
