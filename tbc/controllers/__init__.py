"""Controllers: differential IK (MuJoCo Jacobians, in-env) and batched pytorch-kinematics IK.

The pytorch-kinematics part (:mod:`tbc.controllers.ik`) imports torch and pytorch-kinematics, so it is
loaded on first access only.
"""

from __future__ import annotations

import importlib
from typing import Any

from tbc.controllers.diff_ik import (
    CONSTRAINED_QUAT,
    CONSTRAINED_REST_QPOS,
    GAP_RANGE,
    TILT,
    DifferentialIK,
    constrained_gripper_targets,
    make_yumi_ik,
)

_LAZY = {"YumiArmIK", "build_arm_chain", "yumi_mjcf_xml"}

__all__ = [
    "CONSTRAINED_QUAT",
    "CONSTRAINED_REST_QPOS",
    "GAP_RANGE",
    "TILT",
    "DifferentialIK",
    "YumiArmIK",
    "build_arm_chain",
    "constrained_gripper_targets",
    "make_yumi_ik",
    "yumi_mjcf_xml",
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module("tbc.controllers.ik"), name)
    raise AttributeError(f"module 'tbc.controllers' has no attribute {name!r}")
