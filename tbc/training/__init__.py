"""Training stages: DDPG + HER (+ BC) trainer, its config and evaluation."""

from tbc.training.config import DDPGConfig
from tbc.training.ddpg import TrainResult, load_policy, train_ddpg
from tbc.training.evaluate import evaluate_policy

__all__ = ["DDPGConfig", "TrainResult", "evaluate_policy", "load_policy", "train_ddpg"]
