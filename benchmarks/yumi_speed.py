"""Env step rate of the YuMi envs vs gymnasium-robotics' own FetchPush-v4, side by side in one run.

Rounds alternate between the reference and each YuMi env so machine noise hits both alike; the ratio is
the median over rounds of (env rate / reference rate in the same round). Bar (issue 4): the constrained
YuMi >= 0.6x FetchPush-v4.

Usage: python benchmarks/yumi_speed.py [--steps 1000] [--rounds 3] [--ids tbc/YumiConstrainedPush-v0 ...]
"""

from __future__ import annotations

from _common import speed_benchmark

import tbc.envs

if __name__ == "__main__":
    speed_benchmark("yumi_speed", "FetchPush-v4", [i for i in tbc.envs.ENV_IDS if i.startswith("tbc/Yumi")],
                    bar=0.6, doc=__doc__)
