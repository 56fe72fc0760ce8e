"""TorchRL loss modules: DDPG with HER relabelling and a Q-filtered behaviour-cloning term."""

from tbc.objectives.bc_schedule import BCWeightSchedule
from tbc.objectives.ddpg_bc import DDPGBCLoss

__all__ = ["BCWeightSchedule", "DDPGBCLoss"]
