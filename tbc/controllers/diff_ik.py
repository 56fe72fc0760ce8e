"""Fast differential inverse kinematics on MuJoCo (numpy), and the constrained YuMi command helper.

:class:`DifferentialIK` maps desired site positions (and orientations) of one or more arms to joint
position targets with one damped-least-squares step per call from the current state, using
:func:`mujoco.mj_jacSite`. It is meant to run inside environment steps (about 15-30 us per arm), in a
closed loop with the model's position servos: call it once per control period (0.01 s), write the result
to the arm actuators' ``ctrl``, step the physics. Targets are reached within 5 mm in about 0.15-0.3 s.

The constrained YuMi (the student in the transfer experiments) keeps its two grippers side by side along
world y with fixed orientations (:data:`CONSTRAINED_QUAT`): pointing down, finger slide axis along world x
(as in the ready configuration), tilted by :data:`TILT` (20 deg) about world x with the fingertips
toward each other. The grippers' side faces (both 3 cm finger pads, which the model turns by the same
angle so that they are vertical here) then face each other, so a 5 cm box is squeezed between the two
grippers: the pads touch it at a gripper distance of about 0.067 m, and the :data:`GAP_RANGE` minimum of
0.05 m squeezes it. The tilt keeps the wrists (2.7 cm off the flange axis) on the outer side; pointing
straight down, the natural arm postures put both wrists inward, where they collide at gaps below about
0.12 m. :func:`constrained_gripper_targets` turns a grasp centre and a gap into the two gripper-centre
targets, :data:`CONSTRAINED_REST_QPOS` is a matching reset posture, :func:`make_yumi_ik` builds the
controller.

Measured limits (see tests/test_ik.py): hold the fingers slightly closed (0.005 m) so that
both pads of a gripper land on a 5 cm box's face; a squeezed 2 kg box is carried without slip at
0.2 m/s but slips about 1 cm per 6 cm of lift at 0.5 m/s (the arm servos' damping lowers the squeeze
while moving). With the fixed orientation, the left gripper loses up to about 10 deg of orientation when
it crosses to y < 0.02 at mid height, and targets close to the shoulders and high (x = -0.15, z = 0.25)
are missed by 5-10 mm.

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

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from tbc.envs.yumi_model import ARM_JOINTS, ARMS, GRIPPER_SITES, PAD_TILT, READY_QPOS

__all__ = [
    "DifferentialIK",
    "CONSTRAINED_QUAT",
    "CONSTRAINED_REST_QPOS",
    "GAP_RANGE",
    "TILT",
    "constrained_gripper_targets",
    "pusher_gripper_targets",
    "make_yumi_ik",
]

# Gripper frame axes in world (columns x, y, z). Base: pointing down (z_g = -z_w), finger slide axis x_g
# along world x (left x_g = +x_w, right x_g = -x_w); then tilted by TILT about world x, fingertips inward.
TILT: float = PAD_TILT
"""Inward tilt [rad] of the constrained grippers about world x (= :data:`~tbc.envs.yumi_model.PAD_TILT`)."""
_C, _S = float(np.cos(TILT)), float(np.sin(TILT))
_R_LEFT = np.array([[1.0, 0.0, 0.0], [0.0, -_C, -_S], [0.0, _S, -_C]])
_R_RIGHT = np.array([[-1.0, 0.0, 0.0], [0.0, _C, _S], [0.0, _S, -_C]])


def _mat2quat(mat: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(mat, dtype=float).reshape(9))
    return quat


CONSTRAINED_QUAT: dict[str, tuple[float, ...]] = {
    "l": tuple(float(v) for v in _mat2quat(_R_LEFT)),
    "r": tuple(float(v) for v in _mat2quat(_R_RIGHT)),
}
"""Fixed gripper orientations (w, x, y, z) of the constrained YuMi: pointing down, finger slide axis along
world x, tilted by :data:`TILT` about x with the fingertips inward (left tip toward -y, right toward +y)."""

CONSTRAINED_REST_QPOS: dict[str, tuple[float, ...]] = {
    "l": (0.2155, 0.0779, 0.3588, 0.3478, -0.3477, 0.1796, -2.5972),
    "r": (0.1079, 0.0912, -0.7033, 0.348, 0.5292, 0.1914, -0.7069),
}
"""A configuration per arm with the :data:`CONSTRAINED_QUAT` orientations (grippers at (0.05, +-0.06, 0.12)),
close to :data:`~tbc.envs.yumi_model.READY_QPOS`, wrists on the outer side: the constrained env's reset
posture and the nullspace rest posture of :func:`make_yumi_ik` with the constrained orientation."""

GAP_RANGE: tuple[float, float] = (0.05, 0.20)
"""Gripper-centre distance range of the constrained YuMi [m]."""


def constrained_gripper_targets(
    grasp_centre: Sequence[float] | np.ndarray, gap: float
) -> tuple[np.ndarray, np.ndarray]:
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


def pusher_gripper_targets(
    point: Sequence[float] | np.ndarray, gap: float, side: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Grasp-centre, left and right targets of a one-gripper push: one gripper on ``point``, the other ``gap`` away.

    ``side`` = +1 puts the right gripper on ``point`` (the left one ``gap`` towards +y: pushing towards +y),
    -1 the left one; 0 centres the pair on ``point`` (:func:`constrained_gripper_targets`).

    Example:
        >>> from tbc.controllers.diff_ik import pusher_gripper_targets
        >>> centre, left, right = pusher_gripper_targets([0.1, 0.0, 0.05], 0.1, 1.0)
        >>> centre.tolist(), right.tolist()
        ([0.1, 0.05, 0.05], [0.1, 0.0, 0.05])
    """
    if side not in (-1.0, 0.0, 1.0):
        raise ValueError(f"side must be -1, 0 or +1, got {side!r}")
    centre = np.asarray(point, dtype=float) + np.array([0.0, side * float(gap) / 2, 0.0])
    left, right = constrained_gripper_targets(centre, gap)
    return centre, left, right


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
        rest_qpos: Rest configuration per arm for the nullspace pull (required when
            ``nullspace_gain != 0``).
        max_pos_step: Clip of the position error per call [m] (``None``: no clip). With the tbc YuMi
            servos and a 0.01 s control period, 0.03 m gives a peak TCP speed of about 1.3 m/s (the real
            YuMi's limit is 1.5 m/s), 0.015 m about 0.6 m/s; unclipped, about 5 m/s. It also bounds the
            force with which a blocked gripper presses (the servos are stiff).
        max_rot_step: Clip of the rotation error per call [rad] (``None``: no clip).
        max_joint_step: Clip of ``max |dq|`` per call [rad] (scalar or per joint; the step is scaled, its
            direction kept; ``None``: no clip).

    Raises:
        ValueError: On unknown names, mismatched lengths, arms with different joint counts, or
            non-positive damping.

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
        damping: float = 0.02,
        orientation: Sequence[Sequence[float]] | None = None,
        rot_weight: float = 0.5,
        nullspace_gain: float = 0.0,
        rest_qpos: Sequence[Sequence[float]] | None = None,
        max_pos_step: float | None = 0.03,
        max_rot_step: float | None = 0.2,
        max_joint_step: float | Sequence[float] | None = None,
    ) -> None:
        if isinstance(site_names, str) or len(site_names) == 0:
            raise ValueError(f"site_names must be a non-empty sequence of site names, got {site_names!r}")
        if len(joint_names) != len(site_names):
            raise ValueError(
                f"joint_names needs one list per site ({len(site_names)}), got {len(joint_names)}"
            )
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
        if len(set(self.n_joints)) != 1:
            raise ValueError(f"all arms must have the same number of joints, got {self.n_joints}")

        self.orientation: list[np.ndarray] | None = None
        if orientation is not None:
            self.orientation = [
                self._check_quat(q, f"orientation[{i}]")
                for i, q in enumerate(self._per_arm(orientation, 4, "orientation"))
            ]
        self.rest_qpos: list[np.ndarray] | None = None
        if rest_qpos is not None:
            if len(rest_qpos) != self.n_arms:
                raise ValueError(
                    f"rest_qpos needs one configuration per arm ({self.n_arms}), got {len(rest_qpos)}"
                )
            self.rest_qpos = []
            for i, q in enumerate(rest_qpos):
                q = np.asarray(q, dtype=float)
                if q.shape != (self.n_joints[i],):
                    raise ValueError(
                        f"rest_qpos[{i}] must have {self.n_joints[i]} values, got shape {q.shape}"
                    )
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
        # contiguous dof blocks (one arm) are read as slices, otherwise by index
        self._cols: list[slice | np.ndarray] = [
            slice(int(d[0]), int(d[-1]) + 1) if np.all(np.diff(d) == 1) else d for d in self._dofs
        ]
        self._err = np.zeros(6)
        self._sol = np.zeros(6)
        self._gram6 = np.zeros((6, 6))
        self._gram3 = np.zeros((3, 3))
        self._jac = np.zeros((6, self.n_joints[0]))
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
        if not math.isfinite(float(arr.sum())):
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
        sid, cols, qadr = self._site_ids[i], self._cols[i], self._qadr[i]
        mujoco.mj_jacSite(self.model, data, self._jacp, self._jacr, sid)
        err, jac = self._err, self._jac
        pos_err = err[:3]
        np.subtract(target, data.site_xpos[sid], out=pos_err)
        if self.max_pos_step is not None:
            n = math.sqrt(pos_err @ pos_err)
            if n > self.max_pos_step:
                pos_err *= self.max_pos_step / n
        jac[:3] = self._jacp[:, cols]
        if rot is None:
            err, jac, reg, gram, sol = err[:3], jac[:3], self._eye3, self._gram3, self._sol[:3]
        else:
            m = rot @ data.site_xmat[sid].reshape(3, 3).T  # R_des R_cur^T = exp(w^) for a world-frame error w
            werr = err[3:]
            werr[0] = m[2, 1] - m[1, 2]
            werr[1] = m[0, 2] - m[2, 0]
            werr[2] = m[1, 0] - m[0, 1]
            werr *= 0.5
            if self.max_rot_step is not None:
                n = math.sqrt(werr @ werr)
                if n > self.max_rot_step:
                    werr *= self.max_rot_step / n
            werr *= self.rot_weight
            np.multiply(self._jacr[:, cols], self.rot_weight, out=jac[3:])
            reg, gram, sol = self._eye6, self._gram6, self._sol
        q = data.qpos[qadr]
        np.matmul(jac, jac.T, out=gram)
        gram += reg
        mujoco.mju_cholFactor(gram, 0.0)
        if self.rest_qpos is not None and self.nullspace_gain != 0.0:
            # dq = J+ e + (I - J+ J) pull = pull + J+ (e - J pull), J+ = J^T (J J^T + l^2 I)^-1
            pull = self.nullspace_gain * (self.rest_qpos[i] - q)
            mujoco.mju_cholSolve(sol, gram, err - jac @ pull)
            dq = pull + jac.T @ sol
        else:
            mujoco.mju_cholSolve(sol, gram, err)
            dq = jac.T @ sol
        max_dq = self._max_dq[i]
        if max_dq is not None:
            ratio = float(np.max(np.abs(dq) / max_dq))
            if ratio > 1.0:
                dq /= ratio
        dq += q
        np.minimum(dq, self._hi[i], out=dq)
        np.maximum(dq, self._lo[i], out=dq)
        return dq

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
        if iterations == 1:
            out = np.empty((self.n_arms, self.n_joints[0]))
            for i in range(self.n_arms):
                out[i] = self._step(data, i, targets[i], None if rots is None else rots[i])
            return out
        if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
            raise ValueError(f"iterations must be a positive int, got {iterations!r}")
        if self._scratch is None:
            self._scratch = mujoco.MjData(self.model)
        work = self._scratch
        work.qpos[:] = data.qpos
        out = np.empty((self.n_arms, self.n_joints[0]))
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
    nullspace_gain: float = 0.02,
    rest_qpos: dict[str, Sequence[float]] | None = None,
    **kwargs: object,
) -> DifferentialIK:
    """A :class:`DifferentialIK` for YuMi gripper centres, arms in the given order.

    Args:
        model: Compiled model from :func:`tbc.envs.yumi_model.build_yumi_spec`.
        arms: Which arms, in output order (``"l"``, ``"r"``).
        orientation: ``"constrained"`` (default, :data:`CONSTRAINED_QUAT`), a dict arm -> quaternion, or
            ``None`` for position-only control.
        nullspace_gain: Gain of the nullspace pull toward ``rest_qpos``.
        rest_qpos: Rest posture per arm; default :data:`CONSTRAINED_REST_QPOS` with the constrained
            orientation, :data:`~tbc.envs.yumi_model.READY_QPOS` otherwise.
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
        rest = CONSTRAINED_REST_QPOS if rest_qpos is None else rest_qpos
    else:
        rest = READY_QPOS if rest_qpos is None else rest_qpos
    quats = None if orientation is None else [orientation[a] for a in arms]
    return DifferentialIK(
        model,
        [GRIPPER_SITES[a] for a in arms],
        [ARM_JOINTS[a] for a in arms],
        orientation=quats,
        nullspace_gain=nullspace_gain,
        rest_qpos=[rest[a] for a in arms],
        **kwargs,  # type: ignore[arg-type]
    )
