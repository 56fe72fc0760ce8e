"""Tests of the programmatic YuMi model (kinematics against the facts sheet, dynamics stability)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from tbc.envs.yumi_model import (
    ARM_ACTUATORS,
    ARM_JOINTS,
    ARMS,
    FINGER_ACTUATORS,
    FINGER_JOINTS,
    FINGER_RANGE,
    GRIPPER_SITES,
    JOINT_LIMITS,
    READY_QPOS,
    TABLE_SIZE,
    build_yumi_spec,
    set_ready_pose,
)

# facts sheet (yumi-kinematics.md): gripper centres at the ready and the all-zero configurations
READY_CENTRES = {"l": (0.117, 0.099, 0.185), "r": (0.116, -0.073, 0.190)}
ZERO_CENTRES = {"l": (0.243, -0.085, 0.343), "r": (0.243, 0.086, 0.345)}
CONTROL_SUBSTEPS = 5  # 0.01 s control period


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return build_yumi_spec().compile()


def _site(model: mujoco.MjModel, data: mujoco.MjData, arm: str) -> np.ndarray:
    return data.site_xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, GRIPPER_SITES[arm])].copy()


def _qadr(model: mujoco.MjModel, names: list[str]) -> np.ndarray:
    return np.array([model.joint(n).qposadr[0] for n in names])


def _aid(model: mujoco.MjModel, names: list[str]) -> np.ndarray:
    return np.array([model.actuator(n).id for n in names])


def test_structure(model: mujoco.MjModel) -> None:
    assert model.opt.timestep == 0.002
    assert model.nu == 18 and model.nq == 18
    for arm in ARMS:
        for i, name in enumerate(ARM_JOINTS[arm]):
            jid = model.joint(name).id
            assert model.jnt_limited[jid]
            np.testing.assert_allclose(model.jnt_range[jid], JOINT_LIMITS[i])
            np.testing.assert_allclose(model.jnt_pos[jid], 0.0)  # offsets live in the body frames
            assert model.actuator(ARM_ACTUATORS[arm][i]).forcerange[1] == 300.0
        for name in FINGER_JOINTS[arm]:
            np.testing.assert_allclose(model.jnt_range[model.joint(name).id], FINGER_RANGE)
    assert all(model.jnt_limited)  # pytorch-kinematics gives unlimited joints the range (0, 0)
    table = model.geom("table_top")
    np.testing.assert_allclose(2 * table.size[:2], TABLE_SIZE)
    assert table.pos[2] + table.size[2] == pytest.approx(0.0)  # top surface at z = 0
    # the returned spec is fresh and extensible: a task can add an object and compile again
    spec = build_yumi_spec()
    obj = spec.worldbody.add_body(name="obj", pos=(0.0, 0.0, 0.025))
    obj.add_freejoint()
    obj.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=(0.025, 0.025, 0.025), mass=2.0)
    assert spec.compile().nq == 25


@pytest.mark.parametrize(("qpos", "centres"), [(READY_QPOS, READY_CENTRES), (None, ZERO_CENTRES)])
def test_forward_kinematics_matches_facts(model: mujoco.MjModel, qpos, centres) -> None:
    data = mujoco.MjData(model)
    if qpos is not None:
        set_ready_pose(model, data, qpos)
    mujoco.mj_kinematics(model, data)
    for arm in ARMS:
        err = np.linalg.norm(_site(model, data, arm) - np.array(centres[arm]))
        assert err < 3e-3, (arm, err)  # facts are rounded to 1 mm


def test_left_arm_on_plus_y_and_no_contacts_at_ready(model: mujoco.MjModel) -> None:
    data = mujoco.MjData(model)
    set_ready_pose(model, data)
    mujoco.mj_forward(model, data)
    assert model.body("yumi_link_1_l").pos[1] > 0 > model.body("yumi_link_1_r").pos[1]
    assert data.ncon == 0
    np.testing.assert_allclose(data.ctrl[_aid(model, ARM_ACTUATORS["l"])], READY_QPOS["l"])


def test_hold_ready_two_seconds_drifts_less_than_1mm(model: mujoco.MjModel) -> None:
    data = mujoco.MjData(model)
    set_ready_pose(model, data)
    mujoco.mj_forward(model, data)
    start = {a: _site(model, data, a) for a in ARMS}
    for _ in range(1000):
        mujoco.mj_step(model, data)
    mujoco.mj_kinematics(model, data)
    for arm in ARMS:
        assert np.linalg.norm(_site(model, data, arm) - start[arm]) < 1e-3
    assert np.abs(data.qvel).max() < 1e-3


def test_driving_joints_to_their_limits_stays_finite(model: mujoco.MjModel) -> None:
    data = mujoco.MjData(model)
    lo = np.array([r[0] for r in JOINT_LIMITS])
    hi = np.array([r[1] for r in JOINT_LIMITS])
    for target in (hi + 0.5, lo - 0.5):  # beyond the limits: ctrlrange clips, joint limits hold
        set_ready_pose(model, data)
        for arm in ARMS:
            data.ctrl[_aid(model, ARM_ACTUATORS[arm])] = target
            data.ctrl[_aid(model, FINGER_ACTUATORS[arm])] = 1.0
        for _ in range(500):
            mujoco.mj_step(model, data)
        assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
        assert np.abs(data.qvel).max() < 50.0
        for arm in ARMS:
            q = data.qpos[_qadr(model, ARM_JOINTS[arm])]
            assert np.all(q > lo - 0.1) and np.all(q < hi + 0.1)
            f = data.qpos[_qadr(model, FINGER_JOINTS[arm])]
            assert np.all(f > FINGER_RANGE[0] - 2e-3) and np.all(f < FINGER_RANGE[1] + 2e-3)


def test_gripper_pressed_into_table_makes_contact_and_stays_finite(model: mujoco.MjModel) -> None:
    from tbc.controllers.diff_ik import make_yumi_ik

    data = mujoco.MjData(model)
    set_ready_pose(model, data)
    mujoco.mj_forward(model, data)
    ik = make_yumi_ik(model)
    aid = np.stack([_aid(model, ARM_ACTUATORS[a]) for a in ARMS])
    table = model.geom("table_top").id
    targets = np.array([[0.1, 0.12, -0.05], [0.1, -0.12, -0.05]])  # 5 cm below the table top
    touched = set()
    for _ in range(100):
        data.ctrl[aid] = ik.solve(data, targets)
        for _ in range(CONTROL_SUBSTEPS):
            mujoco.mj_step(model, data)
        for c in data.contact[: data.ncon]:
            if table in (c.geom1, c.geom2):
                other = c.geom2 if c.geom1 == table else c.geom1
                touched.add(model.body(model.geom_bodyid[other]).name)
    assert np.all(np.isfinite(data.qpos)) and np.abs(data.qvel).max() < 10.0
    assert any("gripper_l" in n for n in touched) and any("gripper_r" in n for n in touched)
    mujoco.mj_kinematics(model, data)
    for arm in ARMS:  # held on the table surface, not through it
        assert -0.02 < _site(model, data, arm)[2] < 0.02


def test_arms_collide_with_each_other(model: mujoco.MjModel) -> None:
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)  # all-zero configuration: the arms cross

    def arm_of(geom: int) -> str | None:
        name = model.body(model.geom_bodyid[geom]).name
        for arm in ARMS:
            if name.endswith(f"_{arm}") or name.startswith(f"gripper_{arm}_"):
                return arm
        return None

    pairs = {(arm_of(c.geom1), arm_of(c.geom2)) for c in data.contact[: data.ncon]}
    assert ("l", "r") in pairs or ("r", "l") in pairs
    for _ in range(200):
        mujoco.mj_step(model, data)
    assert np.all(np.isfinite(data.qpos))


def test_fingers_close_and_open(model: mujoco.MjModel) -> None:
    data = mujoco.MjData(model)
    set_ready_pose(model, data)
    for value in (FINGER_RANGE[1], FINGER_RANGE[0]):
        for arm in ARMS:
            data.ctrl[_aid(model, FINGER_ACTUATORS[arm])] = value
        for _ in range(150):
            mujoco.mj_step(model, data)
        for arm in ARMS:
            np.testing.assert_allclose(data.qpos[_qadr(model, FINGER_JOINTS[arm])], value, atol=1e-3)
    assert np.all(np.isfinite(data.qpos))


def test_set_ready_pose_rejects_bad_input(model: mujoco.MjModel) -> None:
    data = mujoco.MjData(model)
    with pytest.raises(ValueError, match="finger"):
        set_ready_pose(model, data, finger=0.5)
    with pytest.raises(ValueError, match="7 values"):
        set_ready_pose(model, data, {"l": (0.0,) * 6, "r": (0.0,) * 7})
