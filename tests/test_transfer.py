"""Translated episodes: transitions are consistent and HER-ready; trackers follow their targets."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from tbc.controllers.tracking import FetchTracker, YumiConstrainedTracker, tracker_parts
from tbc.models import PairedAutoencoder
from tbc.pipeline import build_translator


@pytest.fixture(scope="module")
def episode():
    torch.manual_seed(0)
    ae = PairedAutoencoder(28, 28)
    ae.fit_scalers(torch.randn(64, 28), torch.randn(64, 28))
    tr = build_translator("tbc/FetchPickAndPlace-v0", "tbc/FetchPickAndPlaceSphere-v0", ae)
    return tr, tr.run(seed=3)


def test_transitions_are_consistent(episode):
    tr, ep = episode
    t = ep.transitions
    assert ep.steps == t.shape[0] == 50
    torch.testing.assert_close(t["next", "observation"][:-1], t["observation"][1:])
    assert t["next", "done"][-1].item() and not t["next", "done"][:-1].any()
    assert t["next", "truncated"][-1].item()
    env = tr.student_env.unwrapped
    r = env.compute_reward(t["next", "achieved_goal"].numpy(), t["desired_goal"].numpy(), None)
    np.testing.assert_array_equal(r, t["next", "reward"].squeeze(-1).numpy())


def test_same_seed_same_episode(episode):
    tr, ep = episode
    again = tr.run(seed=3)
    torch.testing.assert_close(again.transitions["action"], ep.transitions["action"])


def test_trackers_move_towards_targets():
    obs = torch.zeros(2, 33)
    td = TensorDict({"observation": obs, "target_grasp_centre": torch.tensor([[0.02, 0.0, -0.01]] * 2),
                     "target_left": torch.tensor([[0.0, 0.1, 0.0]] * 2), "target_right": torch.zeros(2, 3)}, [2])
    a = YumiConstrainedTracker(gain=1.0)(td)["action"]
    assert a.shape == (2, 4) and a[0, 1] > 0 and a[0, 3] < 0
    assert abs(a[0, 0].item() - (2 * (0.1 - 0.05) / 0.15 - 1)) < 1e-6
    with pytest.raises(ValueError, match="gain"):
        FetchTracker(gain=0)
    with pytest.raises(ValueError, match="no tracking controller"):
        tracker_parts("Robby")
