"""ABB YuMi (IRB 14000) on a table, built programmatically with :class:`mujoco.MjSpec`.

The model follows the published kinematics of the real robot (joint placements, axes and limits, see
``shared/facts/yumi-kinematics.md``) with primitive collision geometry (capsules and boxes) around the
chain. It is written for this project; no MJCF file is copied from anywhere.

Layout (world frame = table frame):
    * table top centred at :data:`TABLE_TOP_CENTER` ``(0, 0, 0)``, :data:`TABLE_SIZE` 0.8 m (x) by 1.0 m (y),
      top surface at z = 0; a floor plane at z = :data:`FLOOR_Z`;
    * robot body origin at :data:`ROBOT_BASE_POS` ``(-0.40, 0, 0)``, facing +x; the left arm is on the
      +y side.

Kinematic conventions that keep pytorch-kinematics' MJCF loader exact:
    * every joint sits at its body origin (joint ``pos`` is zero, offsets live in the body frames) and
      turns about the body's local z axis (fingers slide along the gripper x axis);
    * every joint is limited (an unlimited joint gets the range (0, 0) in pytorch-kinematics);
    * one joint per body.

Dynamics:
    * 2 kg per arm link (diagonal inertia 0.1), 0.2 kg gripper base, 0.2 kg per finger;
    * gravity compensation (``gravcomp = 1``) on every robot body, as the real controller does, so the
      position servos track without steady-state sag; it acts as a passive force, outside the actuators'
      force limits;
    * 14 arm position servos (``kp`` :data:`ARM_KP`, critically damped via ``dampratio``, torque limit
      :data:`ARM_TORQUE_LIMIT` N m via ``forcerange``) and one position servo per finger (4 in all,
      ``kp`` :data:`FINGER_KP`, force limit :data:`FINGER_FORCE_LIMIT` N). Fingers are independent:
      command both fingers of a hand with the same target to keep them mirrored;
    * actuators are named after the joints they drive;
    * integrator ``implicitfast`` with a 0.002 s timestep (servo damping is integrated implicitly),
      elliptic friction cones with ``impratio`` 10 (harder friction for squeeze grasps).

Geometry and collisions: one capsule per arm link (radius 5 cm at the shoulder down to 2 cm at the
flange), a gripper "hand" box (8 x 5 x 8 cm) and per finger a 1 x 3 x 5 cm pad that spans 0.087-0.137 m
along the gripper axis (the gripper centre, 0.13 m, sits near the fingertips; pad gap 0.04 - 2 q). The
pads are turned by :data:`PAD_TILT` about the finger slide axis (see there) and have stiffer contacts.
Contacts between a body and its parent (adjacent links, gripper base and fingers, robot body and
shoulders) are excluded; everything else collides (arm-arm, arm-table, arm-robot body, gripper-object).
The robot body (base plate, torso, head) is welded to the world, so it never collides with the table.

Example:
    >>> import mujoco
    >>> from tbc.envs.yumi_model import build_yumi_spec, set_ready_pose, GRIPPER_SITES
    >>> model = build_yumi_spec().compile()
    >>> data = mujoco.MjData(model)
    >>> set_ready_pose(model, data)
    >>> mujoco.mj_forward(model, data)
    >>> data.site(GRIPPER_SITES["l"]).xpos.round(2).tolist()
    [0.12, 0.1, 0.19]
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import mujoco
import numpy as np

__all__ = [
    "ARMS",
    "ARM_JOINTS",
    "ARM_ACTUATORS",
    "FINGER_JOINTS",
    "FINGER_ACTUATORS",
    "GRIPPER_BODIES",
    "GRIPPER_SITES",
    "ARM_LINKS",
    "READY_QPOS",
    "JOINT_LIMITS",
    "JOINT_MAX_SPEED",
    "FINGER_RANGE",
    "PAD_TILT",
    "TABLE_TOP_CENTER",
    "TABLE_SIZE",
    "ROBOT_BASE_POS",
    "FLOOR_Z",
    "TIMESTEP",
    "ARM_KP",
    "ARM_TORQUE_LIMIT",
    "FINGER_KP",
    "FINGER_FORCE_LIMIT",
    "build_yumi_spec",
    "set_ready_pose",
]

ARMS: tuple[str, str] = ("l", "r")
"""Arm suffixes: ``"l"`` (left, +y side) and ``"r"`` (right, -y side)."""

_JOINT_NUMBERS = (1, 2, 7, 3, 4, 5, 6)  # kinematic order of YuMi's joint numbers

ARM_JOINTS: dict[str, list[str]] = {a: [f"yumi_joint_{n}_{a}" for n in _JOINT_NUMBERS] for a in ARMS}
"""Arm joint names per arm in kinematic order 1, 2, 7, 3, 4, 5, 6."""

ARM_ACTUATORS: dict[str, list[str]] = {a: list(names) for a, names in ARM_JOINTS.items()}
"""Arm position-servo names per arm (same names and order as :data:`ARM_JOINTS`)."""

ARM_LINKS: dict[str, list[str]] = {a: [f"yumi_link_{i}_{a}" for i in range(1, 8)] for a in ARMS}
"""Arm link body names per arm, shoulder (link 1) to flange (link 7)."""

FINGER_JOINTS: dict[str, list[str]] = {a: [f"gripper_{a}_joint", f"gripper_{a}_joint_m"] for a in ARMS}
"""Finger slide joints per arm (the second mirrors the first); 0 = open, 0.02 = closed."""

FINGER_ACTUATORS: dict[str, list[str]] = {a: list(names) for a, names in FINGER_JOINTS.items()}
"""Finger position-servo names per arm (same names as :data:`FINGER_JOINTS`)."""

GRIPPER_BODIES: dict[str, str] = {a: f"gripper_{a}_base" for a in ARMS}
"""Gripper base body names per arm."""

GRIPPER_SITES: dict[str, str] = {"l": "gripper_l_center", "r": "gripper_r_center"}
"""Gripper-centre site names per arm (0.13 m along the gripper axis, near the fingertips)."""

READY_QPOS: dict[str, tuple[float, ...]] = {
    "l": (0.5331, 0.046, 0.3148, -0.0206, -0.8999, 1.0898, -2.1024),
    "r": (-0.0875, 0.0288, -0.6761, 0.0196, 0.841, 1.0012, -0.9585),
}
"""Ready configuration per arm (joint order of :data:`ARM_JOINTS`)."""

_LIM_1 = 2.94088
JOINT_LIMITS: tuple[tuple[float, float], ...] = (
    (-_LIM_1, _LIM_1),
    (-2.50455, 0.759218),
    (-_LIM_1, _LIM_1),
    (-2.15548, 1.39626),
    (-5.06145, 5.06145),
    (-1.53589, 2.40855),
    (-3.9968, 3.9968),
)
"""Arm joint limits [rad] in kinematic order (same for both arms)."""

JOINT_MAX_SPEED: tuple[float, ...] = (3.1416, 3.1416, 3.1416, 3.1416, 6.9813, 6.9813, 6.9813)
"""Maximum joint speeds of the real robot [rad/s] in kinematic order (not enforced by the model)."""

FINGER_RANGE: tuple[float, float] = (0.0, 0.02)
"""Finger travel [m]; pad gap = 0.04 - 2 q."""

TABLE_TOP_CENTER: tuple[float, float, float] = (0.0, 0.0, 0.0)
TABLE_SIZE: tuple[float, float] = (0.8, 1.0)
"""Table top size (x, y) [m]."""
ROBOT_BASE_POS: tuple[float, float, float] = (-0.40, 0.0, 0.0)
FLOOR_Z: float = -0.75
TIMESTEP: float = 0.002

ARM_KP: tuple[float, ...] = (14000.0, 22000.0, 12000.0, 9500.0, 3100.0, 2300.0, 1100.0)
"""Arm servo stiffness per joint [N m / rad] in kinematic order, critically damped: about
(100 rad/s)^2 times each joint's reflected inertia, so every joint settles within a few control periods
of 0.01 s (the 2 kg / 0.1 kg m^2 links make the shoulder joints' inertia 1-2 kg m^2)."""
ARM_TORQUE_LIMIT: float = 300.0
FINGER_KP: float = 1000.0
"""Finger servo stiffness [N / m] (critically damped)."""
FINGER_FORCE_LIMIT: float = 20.0

_SQ = math.sqrt(0.5)

# (pos, quat) of each arm body in its parent, links 1..7 then the gripper base; link 1 is per arm.
_SHOULDER = {
    "l": ((0.05355, 0.0725, 0.41492), (0.217632, 0.40848, 0.313437, 0.829179)),
    "r": ((0.05355, -0.0725, 0.41492), (0.219255, -0.407796, 0.31429, -0.828765)),
}
_CHAIN = (
    ((0.03, 0.0, 0.1), (_SQ, _SQ, 0.0, 0.0)),  # link 2 (joint 2)
    ((-0.03, 0.17283, 0.0), (_SQ, -_SQ, 0.0, 0.0)),  # link 3 (joint 7)
    ((-0.04188, 0.0, 0.07873), (0.5, 0.5, -0.5, 0.5)),  # link 4 (joint 3)
    ((0.0405, 0.16461, 0.0), (_SQ, -_SQ, 0.0, 0.0)),  # link 5 (joint 4)
    ((-0.027, 0.0, 0.10039), (_SQ, _SQ, 0.0, 0.0)),  # link 6 (joint 5)
    ((0.027, 0.029, 0.0), (_SQ, -_SQ, 0.0, 0.0)),  # link 7 (joint 6)
    ((0.0, 0.0, 0.007), (0.0, 0.0, 0.0, 1.0)),  # gripper base (fixed)
)
# collision capsule per link in its own frame: (from, to, radius); the forearm (link 5) stops short of
# the wrist so that it clears the flange (link 7), which is two links further down the chain.
_LINK_CAPSULES = (
    ((0.0, 0.0, 0.0), (0.03, 0.0, 0.1), 0.05),
    ((0.0, 0.0, 0.0), (-0.03, 0.17283, 0.0), 0.04),
    ((0.0, 0.0, 0.0), (-0.04188, 0.0, 0.07873), 0.04),
    ((0.0, 0.0, 0.0), (0.0405, 0.16461, 0.0), 0.035),
    ((0.0, 0.0, 0.0), (-0.00945, 0.0, 0.035137), 0.03),
    ((0.0, 0.0, 0.0), (0.0135, 0.0145, 0.0), 0.035),
    ((0.0, 0.0, 0.0), (0.0, 0.0, 0.007), 0.02),
)
_LINK_RGBA = (0.85, 0.85, 0.88, 1.0)
_GRIPPER_RGBA = (0.25, 0.25, 0.28, 1.0)

_LINK_MASS = 2.0
_LINK_INERTIA = (0.1, 0.1, 0.1)
_GRIPPER_MASS = 0.2
_GRIPPER_INERTIA = (2e-4, 2e-4, 2e-4)
_FINGER_MASS = 0.2
_FINGER_INERTIA = (5e-5, 5e-5, 5e-5)

_HAND_HALF = (0.04, 0.025, 0.04)  # gripper hand box (x = finger slide axis), spans z 0..0.08
_CENTER_OFFSET = 0.13  # gripper centre along the gripper axis
_FINGER_POS = 0.0837  # finger mount along the gripper axis
_FINGER_Y = 0.0065  # finger mount offset along the gripper y axis
_PAD_HALF = (0.005, 0.015, 0.025)  # 3 cm wide pads spanning 0.087..0.137 along the gripper axis
_PAD_Z = 0.112 - _FINGER_POS  # pad centre along the gripper axis, in the finger frame
_PAD_X = 0.02 + _PAD_HALF[0]  # inner pad face at 0.02 when open: gap = 0.04 - 2 q
PAD_TILT: float = math.radians(20.0)
"""Finger pads are turned by this angle about the gripper x (finger slide) axis: their grasping faces
(normal along x) are unchanged, their side faces become vertical when the gripper is tilted by
``PAD_TILT`` about world x with the fingertips inward, the constrained YuMi's orientation
(:data:`tbc.controllers.diff_ik.CONSTRAINED_QUAT`), so the two grippers squeeze an object flat."""

# stiffer, harder contacts on the pads (priority 1: their parameters win over the object's), so a
# squeezed object does not sink into them
_PAD_SOLREF = (0.01, 1.0)
_PAD_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)


def _add_arm(spec: mujoco.MjSpec, base: mujoco._specs.MjsBody, arm: str) -> list[tuple[str, str]]:
    """Add one arm (7 links, gripper, fingers, site, actuators) below ``base``; return adjacent pairs."""
    pairs: list[tuple[str, str]] = []
    parent = base
    offsets = [_SHOULDER[arm], *_CHAIN[:6]]
    for i, ((pos, quat), jname) in enumerate(zip(offsets, ARM_JOINTS[arm], strict=True)):
        body = parent.add_body(name=ARM_LINKS[arm][i], pos=pos, quat=quat, gravcomp=1.0)
        body.explicitinertial = True
        body.mass = _LINK_MASS
        body.inertia = _LINK_INERTIA
        child_pos = np.asarray(_CHAIN[i][0])
        body.ipos = 0.5 * child_pos
        lo, hi = JOINT_LIMITS[i]
        body.add_joint(
            name=jname,
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=(0.0, 0.0, 1.0),
            range=(lo, hi),
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            damping=1.0,
            armature=0.01,
        )
        body.add_geom(
            name=f"{ARM_LINKS[arm][i]}_geom",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=(*_LINK_CAPSULES[i][0], *_LINK_CAPSULES[i][1]),
            size=(_LINK_CAPSULES[i][2], 0.0, 0.0),
            rgba=_LINK_RGBA,
        )
        pairs.append((parent.name, body.name))
        parent = body

    gpos, gquat = _CHAIN[6]
    gripper = parent.add_body(name=GRIPPER_BODIES[arm], pos=gpos, quat=gquat, gravcomp=1.0)
    gripper.explicitinertial = True
    gripper.mass = _GRIPPER_MASS
    gripper.inertia = _GRIPPER_INERTIA
    gripper.ipos = (0.0, 0.0, 0.04)
    gripper.add_geom(
        name=f"gripper_{arm}_hand",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=(0.0, 0.0, _HAND_HALF[2]),
        size=_HAND_HALF,
        rgba=_GRIPPER_RGBA,
    )
    gripper.add_site(
        name=GRIPPER_SITES[arm],
        pos=(0.0, 0.0, _CENTER_OFFSET),
        size=(0.005, 0.0, 0.0),
        rgba=(1.0, 0.2, 0.2, 0.6),
        group=3,
    )
    pairs.append((parent.name, gripper.name))
    # finger 1 at -y slides along -x, its mirror at +y slides along +x
    for fname, sign in zip(FINGER_JOINTS[arm], (1.0, -1.0), strict=True):
        finger = gripper.add_body(
            name=f"{fname.replace('_joint', '_finger')}",
            pos=(0.0, -sign * _FINGER_Y, _FINGER_POS),
            gravcomp=1.0,
        )
        finger.explicitinertial = True
        finger.mass = _FINGER_MASS
        finger.inertia = _FINGER_INERTIA
        pad_pos = (sign * _PAD_X, sign * _FINGER_Y, _PAD_Z)  # pads centred on the gripper's y = 0
        finger.ipos = pad_pos
        finger.add_joint(
            name=fname,
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=(-sign, 0.0, 0.0),
            range=FINGER_RANGE,
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            damping=1.0,
            armature=0.01,
        )
        finger.add_geom(
            name=f"{finger.name}_pad",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=pad_pos,
            quat=(math.cos(PAD_TILT / 2), math.sin(PAD_TILT / 2), 0.0, 0.0),
            size=_PAD_HALF,
            rgba=_GRIPPER_RGBA,
            friction=(1.0, 0.01, 0.0001),
            condim=4,
            solref=_PAD_SOLREF,
            solimp=_PAD_SOLIMP,
            priority=1,
        )
        pairs.append((gripper.name, finger.name))

    for jname, kp in zip(ARM_JOINTS[arm], ARM_KP, strict=True):
        act = spec.add_actuator(
            name=jname,
            target=jname,
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            forcelimited=mujoco.mjtLimited.mjLIMITED_TRUE,
            forcerange=(-ARM_TORQUE_LIMIT, ARM_TORQUE_LIMIT),
        )
        act.set_to_position(kp=kp, dampratio=1.0, inheritrange=True)
    for fname in FINGER_JOINTS[arm]:
        act = spec.add_actuator(
            name=fname,
            target=fname,
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            forcelimited=mujoco.mjtLimited.mjLIMITED_TRUE,
            forcerange=(-FINGER_FORCE_LIMIT, FINGER_FORCE_LIMIT),
        )
        act.set_to_position(kp=FINGER_KP, dampratio=1.0, inheritrange=True)
    return pairs


def build_yumi_spec() -> mujoco.MjSpec:
    """Build the YuMi scene (robot, table, floor, light) as an uncompiled :class:`mujoco.MjSpec`.

    The task layer may add objects, goals and cameras to the returned spec before compiling it.

    Returns:
        A fresh spec; ``spec.compile()`` gives the model (18 actuators: 14 arm servos, 4 finger servos).

    Example:
        >>> from tbc.envs.yumi_model import build_yumi_spec
        >>> model = build_yumi_spec().compile()
        >>> model.nu, model.nq, model.opt.timestep
        (18, 18, 0.002)
    """
    spec = mujoco.MjSpec()
    spec.modelname = "yumi"
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0  # harder friction: squeezed objects creep less in the grasp
    spec.visual.global_.offwidth = 640
    spec.visual.global_.offheight = 480

    world = spec.worldbody
    world.add_light(
        name="top_light",
        pos=(0.0, 0.0, 2.0),
        dir=(0.0, 0.0, -1.0),
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
    )
    world.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        pos=(0.0, 0.0, FLOOR_Z),
        size=(2.0, 2.0, 0.05),
        rgba=(0.55, 0.6, 0.65, 1.0),
    )
    table = world.add_body(name="table", pos=TABLE_TOP_CENTER)
    table.add_geom(
        name="table_top",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=(0.0, 0.0, -0.025),
        size=(TABLE_SIZE[0] / 2, TABLE_SIZE[1] / 2, 0.025),
        rgba=(0.72, 0.6, 0.45, 1.0),
    )
    leg_h = (-FLOOR_Z - 0.05) / 2
    for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        table.add_geom(
            name=f"table_leg_{i}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=(sx * 0.36, sy * 0.46, -0.05 - leg_h),
            size=(0.03, 0.03, leg_h),
            rgba=(0.5, 0.42, 0.32, 1.0),
        )

    body = world.add_body(name="yumi_body", pos=ROBOT_BASE_POS)
    body_rgba = (0.8, 0.8, 0.82, 1.0)
    # base plate (behind the table edge) and torso; welded to the world, so they never collide with
    # the table; they do collide with the arms.
    body.add_geom(
        name="yumi_base",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=(-0.13, 0.0, 0.05),
        size=(0.13, 0.2, 0.05),
        rgba=body_rgba,
    )
    body.add_geom(
        name="yumi_torso",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=(-0.1, 0.0, 0.25),
        size=(0.1, 0.09, 0.15),
        rgba=body_rgba,
    )
    body.add_geom(
        name="yumi_head",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=(-0.08, -0.04, 0.45, -0.08, 0.04, 0.45),
        size=(0.06, 0.0, 0.0),
        rgba=body_rgba,
    )

    pairs: list[tuple[str, str]] = []
    for arm in ARMS:
        pairs += _add_arm(spec, body, arm)
    for b1, b2 in pairs:
        spec.add_exclude(bodyname1=b1, bodyname2=b2)
    return spec


def _ids(model: mujoco.MjModel, kind: mujoco.mjtObj, names: Sequence[str]) -> list[int]:
    out = []
    for name in names:
        idx = mujoco.mj_name2id(model, kind, name)
        if idx < 0:
            raise ValueError(f"model has no {kind.name} named {name!r}")
        out.append(idx)
    return out


def set_ready_pose(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    qpos: Mapping[str, Sequence[float]] | None = None,
    finger: float = 0.0,
) -> None:
    """Put both arms at a configuration (default :data:`READY_QPOS`) with zero velocity and matching servo targets.

    Only the robot's joints and actuators are touched (objects added by a task keep their state). Call
    :func:`mujoco.mj_forward` afterwards if you need positions.

    Args:
        model: A compiled model built from :func:`build_yumi_spec`.
        data: Its data.
        qpos: Per-arm joint positions (``{"l": 7 values, "r": 7 values}``), default :data:`READY_QPOS`.
        finger: Finger position for all four fingers, in :data:`FINGER_RANGE` (0 = open).

    Raises:
        ValueError: If a joint/actuator is missing, a configuration has the wrong length, or ``finger``
            is out of range.

    Example:
        >>> import mujoco
        >>> from tbc.envs.yumi_model import build_yumi_spec, set_ready_pose
        >>> model = build_yumi_spec().compile()
        >>> data = mujoco.MjData(model)
        >>> set_ready_pose(model, data)
        >>> round(float(data.ctrl[0]), 4)
        0.5331
    """
    qpos = READY_QPOS if qpos is None else qpos
    if not FINGER_RANGE[0] <= finger <= FINGER_RANGE[1]:
        raise ValueError(f"finger must be in {FINGER_RANGE}, got {finger!r}")
    for arm in ARMS:
        q = np.asarray(qpos[arm], dtype=float)
        if q.shape != (7,):
            raise ValueError(f"qpos[{arm!r}] must have 7 values, got shape {q.shape}")
        jids = _ids(model, mujoco.mjtObj.mjOBJ_JOINT, ARM_JOINTS[arm] + FINGER_JOINTS[arm])
        aids = _ids(model, mujoco.mjtObj.mjOBJ_ACTUATOR, ARM_ACTUATORS[arm] + FINGER_ACTUATORS[arm])
        values = np.concatenate([q, [finger, finger]])
        for jid, aid, v in zip(jids, aids, values, strict=True):
            data.qpos[model.jnt_qposadr[jid]] = v
            data.qvel[model.jnt_dofadr[jid]] = 0.0
            data.ctrl[aid] = v
