"""CrossDecode: standalone, on a TransformedEnv (specs), on a replay buffer."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.envs.utils import check_env_specs

from tbc.envs import make_env
from tbc.models import PairedAutoencoder
from tbc.transforms import CrossDecode


@pytest.fixture()
def ae():
    torch.manual_seed(0)
    model = PairedAutoencoder(28, 36)
    model.fit_scalers(torch.randn(100, 28), torch.randn(100, 36))
    return model


def test_standalone_matches_model(ae):
    t = CrossDecode(ae, parts={"target_grasp_centre": (0, 3)})
    obs, goal = torch.randn(6, 25), torch.randn(6, 3)
    td = t(TensorDict({"observation": obs, "desired_goal": goal}, [6]))
    expected = ae.cross_a_to_b(torch.cat([obs, goal], -1))
    torch.testing.assert_close(td["student_target"], expected)
    torch.testing.assert_close(td["target_grasp_centre"], expected[:, :3])


def test_on_teacher_env_specs(ae):
    env = make_env("tbc/FetchPickAndPlace-v0")
    env.append_transform(CrossDecode(ae, parts={"target_grasp_centre": (0, 3)}))
    check_env_specs(env, seed=0)
    td = env.rollout(3)
    assert td["student_target"].shape == (3, 36)
    assert td["next", "target_grasp_centre"].shape == (3, 3)


def test_on_replay_buffer(ae):
    rb = ReplayBuffer(storage=LazyTensorStorage(10), transform=CrossDecode(ae), batch_size=4)
    rb.extend(TensorDict({"observation": torch.randn(10, 25), "desired_goal": torch.randn(10, 3)}, [10]))
    assert rb.sample()["student_target"].shape == (4, 36)


def test_bad_arguments(ae):
    with pytest.raises(ValueError, match="direction"):
        CrossDecode(ae, direction="sideways")
    with pytest.raises(ValueError, match=r"parts\['x'\]"):
        CrossDecode(ae, parts={"x": (30, 40)})
    with pytest.raises(ValueError, match="expects 28"):
        CrossDecode(ae).decode(torch.randn(2, 5))
