"""End to end: DDPG + HER (tbc.modules, tbc.objectives.ddpg_bc, tbc.replay) learns a 2-D point-mass reach.

The env is pure torch (no MuJoCo): position and goal in [-0.5, 0.5]^2, action in [-1, 1]^2 moves the
point by 0.2 * action, 10 steps, sparse reward 0 within 0.1 of the goal else -1 (HER relabels with
the same function). Success = reward 0 at the last step. 2-3 epochs of 200 updates, about 3-8 s on one
core (seeds 0-3 reached > 0.8 after 1-4 epochs).
"""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.objectives import SoftUpdate

from tbc.modules import make_ddpg_actor_critic
from tbc.objectives.ddpg_bc import DDPGBCLoss
from tbc.replay import EpisodeWriter, make_her_buffer, sparse_goal_reward

torch.set_num_threads(1)

THRESHOLD = 0.1
T = 10
STEP = 0.2


def _reward(achieved: torch.Tensor, desired: torch.Tensor) -> torch.Tensor:
    return sparse_goal_reward(achieved, desired, threshold=THRESHOLD)


def _rollout(policy, n_envs: int, gen: torch.Generator) -> TensorDict:
    pos = torch.rand(n_envs, 2, generator=gen) - 0.5
    goal = torch.rand(n_envs, 2, generator=gen) - 0.5
    steps = []
    for t in range(T):
        td = TensorDict({"observation": pos.clone(), "desired_goal": goal.clone(), "achieved_goal": pos.clone()},
                        [n_envs])
        with torch.no_grad():
            action = policy(td)["action"]
        new = (pos + STEP * action).clamp(-1, 1)
        done = torch.full((n_envs, 1), t == T - 1)
        td["next"] = TensorDict(
            {"observation": new.clone(), "desired_goal": goal.clone(), "achieved_goal": new.clone(),
             "reward": _reward(new, goal).unsqueeze(-1), "done": done, "truncated": done.clone(),
             "terminated": torch.zeros_like(done)},
            [n_envs],
        )
        steps.append(td)
        pos = new
    return torch.stack(steps, 1)  # [n_envs, T], like a collector batch


@pytest.mark.slow
def test_her_ddpg_learns_point_mass_reach():
    torch.manual_seed(0)
    gen = torch.Generator().manual_seed(0)
    ac = make_ddpg_actor_critic(2, 2, 2, hidden=(64, 64))
    loss = DDPGBCLoss(ac.actor, ac.critic)  # gamma 0.98, target clip [-50, 0], action L2 1.0
    updater = SoftUpdate(loss, eps=0.95)
    actor_opt = torch.optim.Adam([p for p in loss.actor_network_params.values(True, True) if p.requires_grad], 1e-3)
    critic_opt = torch.optim.Adam([p for p in loss.value_network_params.values(True, True) if p.requires_grad], 1e-3)
    rb = make_her_buffer(_reward, 100_000, 256, her_ratio=0.8, strategy="future")
    writer = EpisodeWriter(rb)
    def success() -> float:
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            final_reward = _rollout(ac.exploration_policy, 200, gen)["next", "reward"][:, -1]
        return (final_reward == 0).float().mean().item()

    before = success()
    history = []
    for _epoch in range(8):
        for _cycle in range(10):
            data = _rollout(ac.exploration_policy, 4, gen)
            writer.extend(data)
            ac.update_normalizers(data)
            for _ in range(20):
                out = loss(rb.sample())
                actor_opt.zero_grad()
                critic_opt.zero_grad()
                (out["loss_actor"] + out["loss_value"] + out["loss_bc"]).backward()
                actor_opt.step()
                critic_opt.step()
            updater.step()
        history.append(success())
        if history[-1] > 0.8:
            break
    assert writer.pending_frames == 0
    assert max(history) > 0.8, f"success per epoch: {history}"
    assert before < 0.3, f"the untrained policy already succeeds: {before}"
