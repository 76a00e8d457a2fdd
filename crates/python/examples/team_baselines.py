"""The team environments' baselines and throughput (docs/learning.md, "Teams").

- TeamHover-v0: the load's distance from the point at the end of 20 held-out episodes (seeds
  from 1,000,000, which training never draws), flown by the load-geometric team law
  (``action="scenario"``) and by the zero acceleration, for teams of 2 to 6.
- TeamTransport-v0: the team law's deliveries over the same 20 seeds' forests, without
  avoidance and with the lattice planner.
- Throughput, three vehicles, one process: the Rust core stepped from Python, the PettingZoo
  wrapper, and the Rust-stepped vector of 64.

Run: ``python crates/python/examples/team_baselines.py`` (needs PettingZoo).
"""

from __future__ import annotations

import time

import numpy as np

from slung._slung import TeamEnvCore
from slung.envs import team_parallel_env
from slung.team import TeamVectorEnv

HELD_OUT = range(1_000_000, 1_000_020)


def episode(env, seed: int, size: int) -> tuple[float, dict]:
    """Every agent flying the zero action from `seed` to the episode's end: the return and the
    last info."""
    env.reset(seed=seed)
    total, first = 0.0, env.possible_agents[0]
    while env.agents:
        _, rewards, _, _, infos = env.step({a: np.zeros(size) for a in env.agents})
        total += rewards[first]
    return total, infos[first]


for n in range(2, 7):
    for label, action, size in (("team law", "scenario", 0), ("zero acceleration", "acceleration", 3)):
        env = team_parallel_env("TeamHover-v0", action=action, vehicles=n)
        finals, returns, crashes = [], [], 0
        for seed in HELD_OUT:
            total, info = episode(env, seed, size)
            crashes += info["collided"] or info["out_of_bounds"] or info["diverged"]
            finals.append(info["target_distance"])
            returns.append(total)
        finals = np.array(finals)
        print(
            f"TeamHover-v0, {n} vehicles, {label}: within 10 cm {np.mean(finals < 0.10):.0%}, "
            f"median final distance {1000 * np.median(finals):.1f} mm, crashes {crashes}/20, mean return {np.mean(returns):.1f}"
        )

for avoidance in ("none", "lattice_planner"):
    env = team_parallel_env("TeamTransport-v0", action="scenario", avoidance=avoidance)
    outcomes = []
    for seed in HELD_OUT:
        episode(env, seed, 0)
        outcomes.append(env.core.summary["outcome"])
    print(f"TeamTransport-v0, team law, avoidance={avoidance}: delivered {outcomes.count('delivered')}/20")


def rate(step, per_call: int = 1, seconds: float = 5.0) -> float:
    """Team steps per second of `step` (which steps `per_call` teams) over `seconds`."""
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        step()
        steps += per_call
    return steps / (time.perf_counter() - t0)


core = TeamEnvCore("team_hover")
core.reset(0)
zero = np.zeros((3, 3))


def core_step() -> None:
    if any(core.step(zero)[2:4]):
        core.reset(None)


env = team_parallel_env("TeamHover-v0")
env.reset(seed=0)
actions = {a: np.zeros(3) for a in env.possible_agents}


def parallel_step() -> None:
    env.step(actions)
    if not env.agents:
        env.reset()


vector = TeamVectorEnv(64, "TeamHover-v0")
vector.reset(seed=0)
zeros = np.zeros((64, 9))
print(f"TeamEnvCore, 3 vehicles: {rate(core_step):,.0f} team steps/s")
print(f"ParallelEnv, 3 vehicles: {rate(parallel_step):,.0f} team steps/s")
print(f"TeamVectorEnv(64), 3 vehicles: {rate(lambda: vector.step(zeros), 64):,.0f} team steps/s")
