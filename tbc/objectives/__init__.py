"""TorchRL loss modules: DDPG with HER relabelling and a Q-filtered behaviour-cloning term."""

from tbc.objectives.ddpg_bc import BCWeightSchedule, DDPGBCLoss

__all__ = ["BCWeightSchedule", "DDPGBCLoss"]
