"""Env step rate of every tbc Hand env vs gymnasium-robotics' own HandManipulateBlock-v1, in one run.

Rounds alternate between the reference and each Hand env so machine noise hits both alike; the ratio is
the median over rounds of (env rate / reference rate in the same round). Bar (issue 5): >= 0.6.

Usage: python benchmarks/hand_speed.py [--steps 2000] [--rounds 5] [--ids tbc/HandPush-v0 ...]
"""

from __future__ import annotations

from _common import speed_benchmark

import tbc.envs

if __name__ == "__main__":
    speed_benchmark("hand_speed", "HandManipulateBlock-v1", [i for i in tbc.envs.ENV_IDS if i.startswith("tbc/Hand")],
                    bar=0.6, doc=__doc__)
