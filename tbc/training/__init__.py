"""Training stages: DDPG + HER (+ BC) trainer, its config and evaluation."""

from tbc.training.config import DDPGConfig
from tbc.training.ddpg import TrainResult, load_policy, train_ddpg
from tbc.training.evaluate import episode_steps, evaluate_policy

__all__ = ["DDPGConfig", "TrainResult", "episode_steps", "evaluate_policy", "load_policy", "train_ddpg"]
