"""The Shadow Hand scene: gymnasium-robotics' hand on a free forearm above the shared table.

:func:`build_hand_spec` loads gymnasium-robotics' own ``hand/manipulate_block.xml`` (which includes the
hand's ``shared.xml`` and ``robot.xml``) with :meth:`mujoco.MjSpec.from_file` and edits it:

* the block, the target and their materials are deleted (a :class:`~tbc.envs.tasks.Task` adds its own);
* the fixed ``robot0:hand mount`` becomes a carriage with three world-aligned slide joints
  ``robot0:forearm_{x,y,z}`` whose ``ref`` is the rest position, so each slide's ``qpos`` *is* the world
  coordinate of the forearm origin; three force-limited velocity servos ``robot0:A_forearm_{x,y,z}`` drive
  them (ctrl in m/s; the z servo carries a constant gravity feed-forward set at bind time);
* the forearm is turned palm down with the fingers along world +x (thumb towards +y);
* the hand's collision geoms get the raised friction of the task object;
* Fetch's table (``table0``: top centre at world (1.3, 0.75, 0.40), 0.5 x 0.7 m) is added.

Two sites are added on the palm: ``robot0:palm_center`` (centre of the palm's front face) and
``robot0:grasp`` (5 cm under the palm, between the open fingers and the thumb: where an object's centre
should be when the hand closes on it).
"""

from __future__ import annotations

from importlib import resources

import mujoco
import numpy as np

__all__ = [
    "FOREARM_HIGH",
    "FOREARM_LOW",
    "FOREARM_QUAT",
    "GRASP_OFFSET",
    "HAND_JOINTS",
    "PALM_OFFSET",
    "SLIDES",
    "build_hand_spec",
    "hand_asset_path",
]

#: Box (world frame) the forearm origin is kept in: targets are clipped to it.
FOREARM_LOW = np.array([0.65, 0.3, 0.42])
FOREARM_HIGH = np.array([1.75, 1.2, 1.0])
#: Forearm orientation: local z (along the hand) -> world +x, local -y (palm normal) -> world -z.
FOREARM_QUAT = np.array([0.5, 0.5, 0.5, 0.5])
#: World offsets from the forearm origin (hand at rest, wrist straight) of the two palm sites.
PALM_OFFSET = np.array([0.328, 0.011, -0.0111])
GRASP_OFFSET = np.array([0.42, 0.025, -0.061])
#: Offset from the forearm origin to the palm body origin (world axes, forearm palm down).
_PALM_BODY_OFFSET = np.array([0.29, 0.0, 0.0])

SLIDES = ("robot0:forearm_x", "robot0:forearm_y", "robot0:forearm_z")
#: The 24 hand joints in model order (wrist, first/middle/ring/little finger, thumb).
HAND_JOINTS = tuple(
    f"robot0:{j}"
    for j in (
        "WRJ1", "WRJ0",
        "FFJ3", "FFJ2", "FFJ1", "FFJ0",
        "MFJ3", "MFJ2", "MFJ1", "MFJ0",
        "RFJ3", "RFJ2", "RFJ1", "RFJ0",
        "LFJ4", "LFJ3", "LFJ2", "LFJ1", "LFJ0",
        "THJ4", "THJ3", "THJ2", "THJ1", "THJ0",
    )
)


def hand_asset_path() -> str:
    """Path of gymnasium-robotics' ``hand/manipulate_block.xml`` (the source of the hand model).

    Example:
        >>> from tbc.envs.hand_scene import hand_asset_path
        >>> hand_asset_path().endswith("manipulate_block.xml")
        True
    """
    return str(resources.files("gymnasium_robotics") / "envs" / "assets" / "hand" / "manipulate_block.xml")


def _palm_local(world_offset: np.ndarray) -> np.ndarray:
    """Palm-body coordinates of a point given as a world offset from the forearm origin (rest pose)."""
    rel = np.asarray(world_offset, dtype=np.float64) - _PALM_BODY_OFFSET
    # Palm axes in the world: local x -> +y, local y -> +z, local z -> +x.
    return np.array([rel[1], rel[2], rel[0]])


def build_hand_spec(
    rest_pos: np.ndarray,
    *,
    kv: float = 1000.0,
    max_speed: float = 2.5,
    force_limit: float = 150.0,
    friction: tuple[float, float, float] = (1.0, 0.95, 0.01),
) -> mujoco.MjSpec:
    """Hand + forearm carriage + table as an uncompiled :class:`mujoco.MjSpec`.

    Args:
        rest_pos: World position (3,) of the forearm origin at rest (the slides' reference).
        kv: Gain (N s/m) of the three forearm velocity servos.
        max_speed: Largest commanded forearm speed per axis (m/s), the servos' ctrlrange.
        force_limit: Force limit (N) of each forearm servo, on top of the z servo's gravity feed-forward.
        friction: (slide, torsion, roll) friction of the hand's collision geoms.

    Returns:
        The edited spec; the gravity feed-forward of the z servo is set on the compiled model by :meth:`tbc.envs.hand.HandRobot.bind`.

    Example:
        >>> import numpy as np
        >>> from tbc.envs.hand_scene import build_hand_spec
        >>> model = build_hand_spec(np.array([0.88, 0.725, 0.59])).compile()
        >>> model.nu, model.njnt
        (23, 27)
    """
    rest = np.asarray(rest_pos, dtype=np.float64)
    if rest.shape != (3,) or not np.all((rest >= FOREARM_LOW) & (rest <= FOREARM_HIGH)):
        raise ValueError(f"rest_pos must be 3 numbers inside {FOREARM_LOW.tolist()}..{FOREARM_HIGH.tolist()}, got {rest_pos!r}")
    if not (kv > 0 and max_speed > 0 and force_limit > 0):
        raise ValueError(f"kv, max_speed and force_limit must be > 0, got {kv!r}, {max_speed!r}, {force_limit!r}")
    spec = mujoco.MjSpec.from_file(hand_asset_path())
    spec.delete(spec.body("object"))
    spec.delete(spec.body("target"))
    for name in ("material:object", "material:hidden", "material:target"):
        spec.delete(spec.material(name))
    for name in ("texture:object", "texture:hidden"):
        spec.delete(spec.texture(name))
    spec.material("floor_mat").rgba = [0.2, 0.2, 0.2, 1.0]

    quat = mujoco.mjtOrientation.mjORIENTATION_QUAT
    mount = spec.body("robot0:hand mount")
    mount.pos, mount.quat = rest, [1.0, 0.0, 0.0, 0.0]
    mount.alt.type = quat  # the XML gave it an euler angle, which would win over quat
    forearm = spec.body("robot0:forearm")
    forearm.pos, forearm.quat = [0.0, 0.0, 0.0], FOREARM_QUAT
    forearm.alt.type = quat
    for axis, name in enumerate(SLIDES):
        mount.add_joint(
            name=name,
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=np.eye(3)[axis],
            ref=rest[axis],
            range=[FOREARM_LOW[axis] - 0.02, FOREARM_HIGH[axis] + 0.02],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        )
        act = spec.add_actuator(name=name.replace(":", ":A_"), target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_velocity(kv=kv)
        act.ctrlrange = [-max_speed, max_speed]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-force_limit, force_limit]
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE

    palm = spec.body("robot0:palm")
    palm.add_site(name="robot0:palm_center", pos=_palm_local(PALM_OFFSET), size=[0.005] * 3, rgba=[0, 0, 1, 0])
    palm.add_site(name="robot0:grasp", pos=_palm_local(GRASP_OFFSET), size=[0.005] * 3, rgba=[1, 0, 0, 0])
    for geom in spec.geoms:
        if geom.name.startswith("robot0:C_"):
            geom.friction = list(friction)

    spec.add_material(name="table_mat", rgba=[0.93, 0.93, 0.93, 1.0])
    table = spec.worldbody.add_body(name="table0", pos=[1.3, 0.75, 0.2])
    table.add_geom(name="table0", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.25, 0.35, 0.2], mass=2000.0, material="table_mat")
    return spec
