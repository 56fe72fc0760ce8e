"""Env step rate of every tbc Fetch env vs gymnasium-robotics' own FetchPush-v4, side by side in one run.

Rounds alternate between the reference and each env so machine noise hits both alike; the ratio is the
median over rounds of (env rate / reference rate in the same round). Bar (issue 3): >= 0.85.

Usage: python benchmarks/env_speed.py [--steps 2000] [--rounds 5] [--ids tbc/FetchPush-v0 ...]
"""

from __future__ import annotations

from _common import speed_benchmark

import tbc.envs

if __name__ == "__main__":
    speed_benchmark("env_speed", "FetchPush-v4", [i for i in tbc.envs.ENV_IDS if i.startswith("tbc/Fetch")],
                    bar=0.85, doc=__doc__)
