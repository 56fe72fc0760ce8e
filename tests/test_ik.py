"""Tests of the YuMi IK controllers: pytorch-kinematics chain and batched IK, MuJoCo differential IK in
closed loop with the position servos, and the constrained command helper."""

from __future__ import annotations

import itertools

import mujoco
import numpy as np
import pytest
import torch

from tbc.controllers.diff_ik import (
    CONSTRAINED_QUAT,
    CONSTRAINED_REST_QPOS,
    DifferentialIK,
    constrained_gripper_targets,
    make_yumi_ik,
)
from tbc.controllers.ik import YumiArmIK
from tbc.envs.yumi_model import (
    ARM_ACTUATORS,
    ARM_JOINTS,
    ARMS,
    GRIPPER_SITES,
    READY_QPOS,
    build_yumi_spec,
    set_ready_pose,
)

torch.set_num_threads(1)
SUBSTEPS = 5  # 0.01 s control period at the 0.002 s timestep


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return build_yumi_spec().compile()


@pytest.fixture(scope="module")
def pk_iks() -> dict[str, YumiArmIK]:
    return {arm: YumiArmIK(arm) for arm in ARMS}


def _sites(model: mujoco.MjModel) -> list[int]:
    return [model.site(GRIPPER_SITES[a]).id for a in ARMS]


def _arm_actuators(model: mujoco.MjModel) -> np.ndarray:
    return np.array([[model.actuator(n).id for n in ARM_ACTUATORS[a]] for a in ARMS])


def _track(model, data, ik, targets, steps=150):
    """Closed loop: IK once per 0.01 s, arm servos track; returns final site positions."""
    aid = _arm_actuators(model)
    for _ in range(steps):
        data.ctrl[aid] = ik.solve(data, targets)
        for _ in range(SUBSTEPS):
            mujoco.mj_step(model, data)
    mujoco.mj_kinematics(model, data)
    return data.site_xpos[_sites(model)].copy()


def _rot_err_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(a.T @ b) - 1) / 2, -1.0, 1.0))))


# --- pytorch-kinematics chain -------------------------------------------------------------------


@pytest.mark.parametrize("arm", ARMS)
def test_pk_forward_kinematics_matches_mujoco(model, pk_iks, arm) -> None:
    ik = pk_iks[arm]
    gen = torch.Generator().manual_seed(0)
    q = ik.low + torch.rand(32, 7, generator=gen, dtype=torch.float64) * (ik.high - ik.low)
    pos, rot = ik.forward_kinematics(q)
    data = mujoco.MjData(model)
    adr = [model.joint(n).qposadr[0] for n in ARM_JOINTS[arm]]
    sid = model.site(GRIPPER_SITES[arm]).id
    for i in range(q.shape[0]):
        data.qpos[adr] = q[i].numpy()
        mujoco.mj_kinematics(model, data)
        assert np.abs(data.site_xpos[sid] - pos[i].numpy()).max() < 1e-5
        assert np.abs(data.site_xmat[sid].reshape(3, 3) - rot[i].numpy()).max() < 1e-5
    assert not hasattr(ik, "device")
    assert ik.chain.get_joint_parameter_names() == ARM_JOINTS[arm]


@pytest.mark.parametrize("arm", ARMS)
def test_pk_batched_ik_converges_on_reachable_targets(pk_iks, arm) -> None:
    ik = pk_iks[arm]
    gen = torch.Generator().manual_seed(1)
    ready = ik.ready_qpos()
    q_true = torch.clamp(
        ready + 0.6 * torch.randn(64, 7, generator=gen, dtype=torch.float64), ik.low, ik.high
    )
    pos, rot = ik.forward_kinematics(q_true)
    q = ik(ready.expand(64, 7), pos, rot)  # pose targets
    assert q.shape == (64, 7)
    assert torch.all(q >= ik.low - 1e-9) and torch.all(q <= ik.high + 1e-9)
    assert ik.last_converged.float().mean() >= 0.95
    got_pos, got_rot = ik.forward_kinematics(q)
    ok = ik.last_converged
    assert (got_pos[ok] - pos[ok]).norm(dim=-1).max() < 1e-3
    q_pos = ik(ready.expand(64, 7), pos)  # position-only targets
    assert ik.last_converged.float().mean() >= 0.95
    assert (ik.forward_kinematics(q_pos)[0] - pos)[ik.last_converged].norm(dim=-1).max() < 1e-3


def test_pk_ik_accepts_quaternions_and_dtype_moves(pk_iks) -> None:
    ik = YumiArmIK("l", iterations=40)
    quat = torch.tensor([CONSTRAINED_QUAT["l"]], dtype=torch.float64)
    ik(ik.ready_qpos(), torch.tensor([[0.05, 0.06, 0.12]]), quat)
    assert bool(ik.last_converged.all())
    ik32 = ik.float()
    q = ik32(torch.zeros(2, 7), torch.tensor([[0.1, 0.1, 0.1], [0.05, 0.1, 0.2]]))
    assert q.dtype == torch.float32
    with pytest.raises(ValueError, match=r"\[N, 7\]"):
        ik32(torch.zeros(2, 6), torch.zeros(2, 3))
    with pytest.raises(ValueError, match="target_pos"):
        ik32(torch.zeros(2, 7), torch.zeros(3, 3))
    with pytest.raises(TypeError):
        ik32.forward_kinematics(np.zeros((1, 7)))
    with pytest.raises(ValueError, match="arm"):
        YumiArmIK("x")


# --- differential IK in closed loop with the servos -----------------------------------------------


def test_constrained_rest_posture(model) -> None:
    data = mujoco.MjData(model)
    set_ready_pose(model, data, CONSTRAINED_REST_QPOS)
    mujoco.mj_forward(model, data)
    assert data.ncon == 0
    ik = make_yumi_ik(model)
    pos, mat = ik.site_pose(data)
    np.testing.assert_allclose(pos, [[0.05, 0.06, 0.12], [0.05, -0.06, 0.12]], atol=2e-3)
    for i in range(2):
        assert _rot_err_deg(mat[i], ik.orientation[i]) < 1.0
    for i, arm in enumerate(ARMS):  # wrists (link 6) on the outer side of their gripper
        wrist = data.body(f"yumi_link_6_{arm}").xpos
        assert (wrist[1] - pos[i, 1]) * (1 if arm == "l" else -1) > 0.02


_GRID = [
    (x, y, z)
    for x, y, z in itertools.product((-0.15, 0.0, 0.15), (0.04, 0.12, 0.2), (0.03, 0.14, 0.25))
    if not (x == -0.15 and z == 0.25 and y < 0.2)  # close to the shoulders and high: wrist orientation lost
]


@pytest.mark.parametrize("orientation", ["constrained", None])
def test_diff_ik_tracks_workspace_grid_with_servos(model, orientation) -> None:
    """Both arms at once, each to its own side of the workspace (mirrored), real servo simulation."""
    ik = make_yumi_ik(model, orientation=orientation)
    data = mujoco.MjData(model)
    worst = 0.0
    for x, y, z in _GRID:
        set_ready_pose(model, data, CONSTRAINED_REST_QPOS)
        mujoco.mj_forward(model, data)
        targets = np.array([[x, y, z], [x, -y, z]])
        final = _track(model, data, ik, targets)
        worst = max(worst, float(np.linalg.norm(final - targets, axis=1).max()))
        assert np.all(np.isfinite(data.qpos))
    assert worst < 5e-3, worst


def test_diff_ik_tracks_random_constrained_commands(model) -> None:
    rng = np.random.default_rng(0)
    ik = make_yumi_ik(model)
    data = mujoco.MjData(model)
    set_ready_pose(model, data, CONSTRAINED_REST_QPOS)
    mujoco.mj_forward(model, data)
    pos_err, rot_err = [], []
    for _ in range(12):  # consecutive commands, no reset in between
        centre = np.array([rng.uniform(-0.12, 0.12), rng.uniform(-0.12, 0.12), rng.uniform(0.03, 0.25)])
        targets = np.stack(constrained_gripper_targets(centre, rng.uniform(0.06, 0.2)))
        final = _track(model, data, ik, targets, steps=100)
        pos_err.append(np.linalg.norm(final - targets, axis=1).max())
        mat = data.site_xmat[_sites(model)].reshape(2, 3, 3)
        rot_err.append(max(_rot_err_deg(mat[i], ik.orientation[i]) for i in range(2)))
    assert max(pos_err) < 5e-3, pos_err
    assert np.median(rot_err) < 2.0, rot_err


def test_diff_ik_iterations_converge_kinematically(model) -> None:
    data = mujoco.MjData(model)
    set_ready_pose(model, data)
    mujoco.mj_forward(model, data)
    ik = make_yumi_ik(model, arms=("r",))
    target = np.array([[0.05, -0.1, 0.08]])
    q = ik.solve(data, target, iterations=100)
    check = mujoco.MjData(model)
    check.qpos[:] = data.qpos
    check.qpos[[model.joint(n).qposadr[0] for n in ARM_JOINTS["r"]]] = q[0]
    mujoco.mj_kinematics(model, check)
    pos, mat = ik.site_pose(check)
    assert np.linalg.norm(pos[0] - target[0]) < 1e-3
    assert _rot_err_deg(mat[0], ik.orientation[0]) < 0.5
    np.testing.assert_array_equal(data.qpos[:7], READY_QPOS["l"])  # data untouched


def test_diff_ik_respects_joint_limits(model) -> None:
    data = mujoco.MjData(model)
    set_ready_pose(model, data)
    mujoco.mj_forward(model, data)
    ik = DifferentialIK(model, [GRIPPER_SITES["l"]], [ARM_JOINTS["l"]], max_pos_step=None, max_joint_step=0.1)
    q = ik.solve(data, [[2.0, 2.0, 2.0]])  # far out of reach
    jids = [model.joint(n).id for n in ARM_JOINTS["l"]]
    assert np.all(q[0] >= model.jnt_range[jids, 0]) and np.all(q[0] <= model.jnt_range[jids, 1])
    assert np.abs(q[0] - data.qpos[:7]).max() <= 0.1 + 1e-12


def test_diff_ik_rejects_bad_input(model) -> None:
    ik = make_yumi_ik(model)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with pytest.raises(ValueError, match="target_pos"):
        ik.solve(data, np.zeros((3, 3)))
    with pytest.raises(ValueError, match="finite"):
        ik.solve(data, [[np.nan, 0, 0], [0, 0, 0]])
    with pytest.raises(ValueError, match="quaternion"):
        ik.solve(data, np.zeros((2, 3)), target_quat=np.zeros((2, 4)))
    with pytest.raises(ValueError, match="iterations"):
        ik.solve(data, np.zeros((2, 3)), iterations=0)
    with pytest.raises(ValueError, match="no site"):
        DifferentialIK(model, ["nope"], [ARM_JOINTS["l"]])
    with pytest.raises(ValueError, match="no joint"):
        DifferentialIK(model, [GRIPPER_SITES["l"]], [["nope"]])
    with pytest.raises(ValueError, match="damping"):
        DifferentialIK(model, [GRIPPER_SITES["l"]], [ARM_JOINTS["l"]], damping=0.0)
    with pytest.raises(ValueError, match="rest_qpos"):
        DifferentialIK(model, [GRIPPER_SITES["l"]], [ARM_JOINTS["l"]], nullspace_gain=0.1)
    with pytest.raises(ValueError, match="arm"):
        make_yumi_ik(model, arms=("x",))


# --- constrained command helper ---------------------------------------------------------------------


def test_constrained_targets_geometry() -> None:
    left, right = constrained_gripper_targets(np.array([0.1, -0.02, 0.07]), 0.12)
    np.testing.assert_allclose(left, [0.1, 0.04, 0.07])
    np.testing.assert_allclose(right, [0.1, -0.08, 0.07])
    np.testing.assert_allclose((left + right) / 2, [0.1, -0.02, 0.07])
    with pytest.raises(ValueError, match="gap"):
        constrained_gripper_targets([0, 0, 0], -0.1)
    with pytest.raises(ValueError, match="grasp_centre"):
        constrained_gripper_targets([0, 0], 0.1)


def test_constrained_grippers_squeeze_and_lift_a_box() -> None:
    """The fixed orientation lets the two grippers squeeze a 5 cm, 2 kg box and carry it (0.2 m/s)."""
    spec = build_yumi_spec()
    body = spec.worldbody.add_body(name="box", pos=(0.05, 0.0, 0.025))
    body.add_freejoint()
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=(0.025, 0.025, 0.025), mass=2.0)
    model = spec.compile()
    data = mujoco.MjData(model)
    set_ready_pose(model, data, CONSTRAINED_REST_QPOS, finger=0.005)
    mujoco.mj_forward(model, data)
    ik = make_yumi_ik(model)
    box = model.body("box").id

    def command(centre, gap, steps):
        _track(model, data, ik, np.stack(constrained_gripper_targets(centre, gap)), steps=steps)

    command([0.05, 0.0, 0.10], 0.14, 60)  # above, open
    command([0.05, 0.0, 0.025], 0.14, 60)  # down around the box
    command([0.05, 0.0, 0.025], 0.05, 60)  # squeeze
    pads = {
        model.geom_bodyid[c.geom1] for c in data.contact[: data.ncon] if model.geom_bodyid[c.geom2] == box
    }
    pads |= {
        model.geom_bodyid[c.geom2] for c in data.contact[: data.ncon] if model.geom_bodyid[c.geom1] == box
    }
    assert {model.body(b).name for b in pads} >= {"gripper_l_finger", "gripper_r_finger"}
    start = data.xpos[box].copy()
    for k in range(1, 31):  # lift 6 cm at 0.2 m/s
        command([0.05, 0.0, 0.025 + 0.002 * k], 0.05, 1)
    command([0.05, 0.0, 0.085], 0.05, 30)
    assert data.xpos[box][2] - start[2] > 0.055
    assert np.all(np.isfinite(data.qpos))


@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.parametrize("arm", ARMS)
def test_pk_ik_256_targets_20_iterations_from_ready(arm, seed) -> None:
    """Issue #4's check: 256 random reachable targets per arm, <= 20 iterations from the ready pose.

    Targets are the forward kinematics of random configurations around the ready pose (0.6 rad per
    joint, clamped to the limits); no restarts are allowed, so this is 20 iterations and nothing more.
    """
    ik = YumiArmIK(arm, iterations=20, restarts=0)
    gen = torch.Generator().manual_seed(seed)
    ready = ik.ready_qpos()
    q_true = torch.clamp(ready + 0.6 * torch.randn(256, 7, generator=gen, dtype=torch.float64), ik.low, ik.high)
    pos, _ = ik.forward_kinematics(q_true)
    q = ik(ready.expand(256, 7), pos)
    err = (ik.forward_kinematics(q)[0] - pos).norm(dim=-1)
    assert float(err.max()) < 5e-3, float(err.max())
    assert torch.isfinite(q).all()
    assert bool(((q >= ik.low) & (q <= ik.high)).all())
