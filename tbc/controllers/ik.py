"""Batched inverse kinematics for one YuMi arm with pytorch-kinematics (a :class:`torch.nn.Module`).

The kinematic chain is built from the compiled tbc YuMi model (:func:`tbc.envs.yumi_model.build_yumi_spec`
compiled and saved with :meth:`mujoco.MjSpec.to_xml`, then :func:`pytorch_kinematics.build_chain_from_mjcf`),
from the world to the arm's ``gripper_*_center`` site, so its forward kinematics match MuJoCo's (the model
puts every joint at its body origin and limits every joint, which pytorch-kinematics needs).

:class:`YumiArmIK` runs damped-least-squares iterations on a batch of N targets at once, with an active
set for joints at their limits, adaptive damping, per-row convergence freezing and random restarts for
the rows that did not converge.

Example:
    >>> import torch
    >>> from tbc.controllers.ik import YumiArmIK
    >>> ik = YumiArmIK("l")
    >>> q_true = ik.ready_qpos().expand(4, 7) + 0.2
    >>> pos, rot = ik.forward_kinematics(q_true)
    >>> q = ik(ik.ready_qpos().expand(4, 7), pos, rot)
    >>> bool((ik.forward_kinematics(q)[0] - pos).norm(dim=-1).max() < 1e-3)
    True
"""

from __future__ import annotations

import functools

import pytorch_kinematics as pk
import torch
from torch import nn

from tbc.envs.yumi_model import ARM_JOINTS, ARMS, GRIPPER_SITES, READY_QPOS, build_yumi_spec

__all__ = ["YumiArmIK", "yumi_mjcf_xml", "build_arm_chain"]


@functools.lru_cache(maxsize=1)
def yumi_mjcf_xml() -> str:
    """The compiled tbc YuMi model as an MJCF string (cached).

    Returns:
        XML text that :func:`pytorch_kinematics.build_chain_from_mjcf` can load.

    Example:
        >>> from tbc.controllers.ik import yumi_mjcf_xml
        >>> "gripper_l_center" in yumi_mjcf_xml()
        True
    """
    spec = build_yumi_spec()
    spec.compile()
    return spec.to_xml()


def build_arm_chain(arm: str, xml: str | None = None, dtype: torch.dtype = torch.float64) -> pk.SerialChain:
    """A pytorch-kinematics serial chain from the world to one arm's gripper-centre site.

    Args:
        arm: ``"l"`` or ``"r"``.
        xml: MJCF text of a model built from :func:`~tbc.envs.yumi_model.build_yumi_spec` (default:
            :func:`yumi_mjcf_xml`); it may contain task objects.
        dtype: Chain dtype (float64 keeps FK within 1e-12 of MuJoCo).

    Returns:
        The chain; its joint order is :data:`~tbc.envs.yumi_model.ARM_JOINTS` ``[arm]``.

    Raises:
        ValueError: If ``arm`` is unknown or the chain's joints are not the expected ones.

    Example:
        >>> from tbc.controllers.ik import build_arm_chain
        >>> build_arm_chain("r").get_joint_parameter_names()[0]
        'yumi_joint_1_r'
    """
    if arm not in ARMS:
        raise ValueError(f"arm must be one of {ARMS}, got {arm!r}")
    chain = pk.build_chain_from_mjcf(yumi_mjcf_xml() if xml is None else xml)
    serial = pk.SerialChain(chain, GRIPPER_SITES[arm])
    serial = serial.to(dtype=dtype)
    names = serial.get_joint_parameter_names()
    if names != ARM_JOINTS[arm]:
        raise ValueError(f"chain joints {names} differ from the expected {ARM_JOINTS[arm]}")
    return serial


def _quat_to_mat(quat: torch.Tensor) -> torch.Tensor:
    q = quat / quat.norm(dim=-1, keepdim=True)
    w, x, y, z = q.unbind(-1)
    return torch.stack(
        (
            1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
        ),
        dim=-1,
    ).reshape(*q.shape[:-1], 3, 3)  # fmt: skip


class YumiArmIK(nn.Module):
    """Batched damped-least-squares IK for one YuMi arm's gripper centre (pytorch-kinematics).

    ``forward(q0, target_pos, target_rot=None)`` iterates
    ``dq = J^T (J J^T + lambda^2 I)^-1 e`` (position error, plus ``rot_weight`` times the rotation error
    when a target orientation is given) with an active set for joints at their limits (a blocked joint
    leaves the Jacobian and the others take over), keeps a step only where it lowers the error
    (``lambda`` starts at ``damping``, halves after a kept step and grows 4x after a rejected one),
    freezes rows whose errors are below the tolerances, and restarts non-converged rows from random
    configurations ``restarts`` times.
    Parameters and buffers define the device and dtype (``ik.to("cuda")`` moves everything, the chain
    follows on the next call).

    Args:
        arm: ``"l"`` or ``"r"``.
        iterations: DLS iterations per attempt.
        restarts: Extra attempts from random configurations for rows that did not converge.
        damping: Initial DLS damping ``lambda`` (adapted per row).
        rot_weight: Rotation-error weight [m/rad].
        max_step: Clip of ``max |dq|`` per iteration [rad].
        pos_tol: Position tolerance [m] for convergence.
        rot_tol: Rotation tolerance [rad] for convergence (ignored for position-only targets).
        seed: Seed of the restart generator (restarts are reproducible per call).
        xml: Optional MJCF text to build the chain from (default: the plain YuMi scene).
        dtype: Floating dtype of chain and buffers.

    Raises:
        ValueError: On an unknown arm or non-positive settings.

    Example:
        >>> import torch
        >>> from tbc.controllers.ik import YumiArmIK
        >>> ik = YumiArmIK("r")
        >>> pos, rot = ik.forward_kinematics(ik.ready_qpos())
        >>> [round(v, 3) for v in pos[0].tolist()]
        [0.116, -0.073, 0.19]
    """

    def __init__(
        self,
        arm: str,
        iterations: int = 60,
        restarts: int = 3,
        damping: float = 0.02,
        rot_weight: float = 0.5,
        max_step: float = 0.3,
        pos_tol: float = 1e-3,
        rot_tol: float = 1e-2,
        seed: int = 0,
        xml: str | None = None,
        dtype: torch.dtype = torch.float64,
    ) -> None:
        super().__init__()
        for name, value in (("iterations", iterations), ("restarts", restarts)):
            if (
                isinstance(value, bool)
                or not isinstance(value, int)
                or value < (1 if name == "iterations" else 0)
            ):
                raise ValueError(
                    f"{name} must be an int >= {1 if name == 'iterations' else 0}, got {value!r}"
                )
        for name, value in (
            ("damping", damping), ("rot_weight", rot_weight), ("max_step", max_step),
            ("pos_tol", pos_tol), ("rot_tol", rot_tol),
        ):  # fmt: skip
            if not value > 0:
                raise ValueError(f"{name} must be > 0, got {value!r}")
        self.arm = arm
        self.chain = build_arm_chain(arm, xml, dtype)
        self.iterations = iterations
        self.restarts = restarts
        self.damping = float(damping)
        self.rot_weight = float(rot_weight)
        self.max_step = float(max_step)
        self.pos_tol = float(pos_tol)
        self.rot_tol = float(rot_tol)
        self.seed = int(seed)
        low, high = self.chain.get_joint_limits()
        self.register_buffer("low", torch.tensor(low, dtype=dtype))
        self.register_buffer("high", torch.tensor(high, dtype=dtype))
        self.register_buffer("ready", torch.tensor(READY_QPOS[arm], dtype=dtype))
        #: per-row convergence flags and final errors of the last call
        self.last_converged: torch.Tensor | None = None
        self.last_pos_err: torch.Tensor | None = None
        self.last_rot_err: torch.Tensor | None = None

    def ready_qpos(self) -> torch.Tensor:
        """The ready configuration as a ``(1, 7)`` tensor on the module's device.

        Example:
            >>> from tbc.controllers.ik import YumiArmIK
            >>> YumiArmIK("l").ready_qpos().shape
            torch.Size([1, 7])
        """
        return self.ready.unsqueeze(0).clone()

    def _sync_chain(self) -> None:
        ref = self.low
        if str(self.chain.device) != str(ref.device) or self.chain.dtype != ref.dtype:
            self.chain.to(dtype=ref.dtype, device=ref.device)

    def _check_q(self, q: torch.Tensor, what: str) -> torch.Tensor:
        if not isinstance(q, torch.Tensor):
            raise TypeError(f"{what} must be a torch.Tensor, got {type(q).__name__}")
        if q.ndim != 2 or q.shape[-1] != 7:
            raise ValueError(f"{what} must have shape [N, 7], got {tuple(q.shape)}")
        return q.to(dtype=self.low.dtype, device=self.low.device)

    def forward_kinematics(self, q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Gripper-centre positions ``[N, 3]`` and rotation matrices ``[N, 3, 3]`` (world frame).

        Args:
            q: Joint positions ``[N, 7]`` (order of :data:`~tbc.envs.yumi_model.ARM_JOINTS`).

        Raises:
            TypeError: If ``q`` is not a tensor.
            ValueError: If ``q`` does not have shape ``[N, 7]``.

        Example:
            >>> import torch
            >>> from tbc.controllers.ik import YumiArmIK
            >>> pos, rot = YumiArmIK("l").forward_kinematics(torch.zeros(2, 7))
            >>> [round(v, 2) for v in pos[0].tolist()]
            [0.24, -0.09, 0.34]
        """
        q = self._check_q(q, "q")
        self._sync_chain()
        mat = self.chain.forward_kinematics(q).get_matrix()
        return mat[:, :3, 3], mat[:, :3, :3]

    def _errors(
        self, q: torch.Tensor, target_pos: torch.Tensor, target_rot: torch.Tensor | None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        jac, pose = self.chain.jacobian(q, ret_eef_pose=True)
        err = target_pos - pose[:, :3, 3]
        if target_rot is None:
            return jac[:, :3], err, err.new_zeros(err.shape[0])
        cur = pose[:, :3, :3]
        rot_err = 0.5 * torch.linalg.cross(cur.transpose(1, 2), target_rot.transpose(1, 2), dim=-1).sum(dim=1)
        cos = ((cur * target_rot).sum(dim=(1, 2)) - 1.0) / 2.0
        angle = torch.arccos(cos.clamp(-1.0, 1.0))
        w = self.rot_weight
        return torch.cat((jac[:, :3], w * jac[:, 3:]), dim=1), torch.cat((err, w * rot_err), dim=1), angle

    def _solve_step(self, q: torch.Tensor, jac: torch.Tensor, err: torch.Tensor, lam: torch.Tensor) -> torch.Tensor:
        """One damped-least-squares step with an active set of joints at their limits.

        A joint that sits at a limit and that the step would push further out is removed from the
        Jacobian and the step is solved again (up to three passes), so the other joints take over its
        share instead of the clamp silently eating it.
        """
        free = torch.ones_like(q)
        eye = torch.eye(jac.shape[1], dtype=q.dtype, device=q.device)
        for _ in range(3):
            jf = jac * free.unsqueeze(1)
            sol = torch.linalg.solve(jf @ jf.transpose(1, 2) + lam.square() * eye, err.unsqueeze(-1))
            dq = (jf.transpose(1, 2) @ sol).squeeze(-1)
            blocked = ((q <= self.low + 1e-9) & (dq < 0)) | ((q >= self.high - 1e-9) & (dq > 0))
            newly = blocked & (free > 0)
            if not bool(newly.any()):
                break
            free = free * (~blocked).to(q.dtype)
        scale = (dq.abs().amax(dim=-1, keepdim=True) / self.max_step).clamp(min=1.0)
        return dq / scale

    def _converged(self, err: torch.Tensor, angle: torch.Tensor, rotation: bool) -> torch.Tensor:
        done = err[:, :3].norm(dim=-1) < self.pos_tol
        return done & (angle < self.rot_tol) if rotation else done

    def _iterate(
        self, q: torch.Tensor, target_pos: torch.Tensor, target_rot: torch.Tensor | None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        # Levenberg-Marquardt style: a step is kept only if it lowers the row's weighted error; the
        # damping halves after an accepted step and grows 4x after a rejected one.
        rotation = target_rot is not None
        lam = torch.full((q.shape[0], 1, 1), self.damping, dtype=q.dtype, device=q.device)
        jac, err, angle = self._errors(q, target_pos, target_rot)
        cost = err.norm(dim=-1)
        for _ in range(self.iterations):
            done = self._converged(err, angle, rotation)
            if bool(done.all()):
                break
            dq = self._solve_step(q, jac, err, lam)
            q_new = torch.clamp(q + dq, self.low, self.high)
            jac_new, err_new, angle_new = self._errors(q_new, target_pos, target_rot)
            cost_new = err_new.norm(dim=-1)
            keep = (cost_new < cost) & ~done
            q = torch.where(keep.unsqueeze(-1), q_new, q)
            jac = torch.where(keep.view(-1, 1, 1), jac_new, jac)
            err = torch.where(keep.unsqueeze(-1), err_new, err)
            angle = torch.where(keep, angle_new, angle)
            cost = torch.where(keep, cost_new, cost)
            lam = torch.where(keep.view(-1, 1, 1), (0.5 * lam).clamp(min=1e-3), 4.0 * lam)
        return q, self._converged(err, angle, rotation), err[:, :3].norm(dim=-1), angle

    @torch.no_grad()
    def forward(
        self, q0: torch.Tensor, target_pos: torch.Tensor, target_rot: torch.Tensor | None = None
    ) -> torch.Tensor:
        """Joint targets ``[N, 7]`` that put the gripper centre at ``target_pos`` (and ``target_rot``).

        Args:
            q0: Start configurations ``[N, 7]`` (e.g. the current joint positions).
            target_pos: Target positions ``[N, 3]`` (world frame).
            target_rot: Optional target orientations, rotation matrices ``[N, 3, 3]`` or quaternions
                (w, x, y, z) ``[N, 4]``; ``None`` solves for position only.

        Returns:
            Joint positions ``[N, 7]`` within the limits. Rows that did not converge hold the best
            attempt; :attr:`last_converged`, :attr:`last_pos_err` and :attr:`last_rot_err` tell which.

        Raises:
            TypeError: If an input is not a tensor.
            ValueError: On wrong shapes or non-finite targets.

        Example:
            >>> import torch
            >>> from tbc.controllers.ik import YumiArmIK
            >>> ik = YumiArmIK("l")
            >>> q = ik(ik.ready_qpos(), torch.tensor([[0.1, 0.1, 0.1]]))
            >>> bool(ik.last_converged.all())
            True
        """
        q0 = self._check_q(q0, "q0")
        n = q0.shape[0]
        if not isinstance(target_pos, torch.Tensor):
            raise TypeError(f"target_pos must be a torch.Tensor, got {type(target_pos).__name__}")
        if tuple(target_pos.shape) != (n, 3):
            raise ValueError(f"target_pos must have shape [{n}, 3], got {tuple(target_pos.shape)}")
        target_pos = target_pos.to(q0)
        if not bool(torch.isfinite(target_pos).all()):
            raise ValueError("target_pos must be finite")
        rot = None
        if target_rot is not None:
            if not isinstance(target_rot, torch.Tensor):
                raise TypeError(f"target_rot must be a torch.Tensor, got {type(target_rot).__name__}")
            target_rot = target_rot.to(q0)
            if tuple(target_rot.shape) == (n, 4):
                rot = _quat_to_mat(target_rot)
            elif tuple(target_rot.shape) == (n, 3, 3):
                rot = target_rot
            else:
                raise ValueError(
                    f"target_rot must have shape [{n}, 3, 3] or [{n}, 4], got {tuple(target_rot.shape)}"
                )
            if not bool(torch.isfinite(rot).all()):
                raise ValueError("target_rot must be finite")
        self._sync_chain()
        q = torch.clamp(q0, self.low, self.high)
        q, done, pos_err, angle = self._iterate(q, target_pos, rot)
        gen = torch.Generator(device=q.device).manual_seed(self.seed)
        for _ in range(self.restarts):
            todo = (~done).nonzero().squeeze(-1)
            if todo.numel() == 0:
                break
            u = torch.rand(todo.numel(), 7, generator=gen, device=q.device, dtype=q.dtype)
            start = self.low + u * (self.high - self.low)
            start = 0.5 * (start + self.ready)  # stay near the ready branch
            q_r, done_r, pe_r, ang_r = self._iterate(
                start, target_pos[todo], None if rot is None else rot[todo]
            )
            better = done_r | (pe_r < pos_err[todo])
            idx = todo[better]
            q[idx], done[idx], pos_err[idx], angle[idx] = (
                q_r[better],
                done_r[better],
                pe_r[better],
                ang_r[better],
            )
        self.last_converged, self.last_pos_err, self.last_rot_err = done, pos_err, angle
        return q
