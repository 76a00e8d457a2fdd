"""Speed of slung from Python, as medians (docs/performance.md):

    pip install ./crates/python
    python crates/python/benches/bench.py

- `scenario.run()` of paper-exp3 (no log), against the Rust run timed in the same process
  through the same call with the state recording skipped is not possible from here, so the
  Rust figure is criterion's `cargo bench -p slung-sim --bench closed_loop -- paper_exp3/no_log`;
- one environment: `step` calls per second through gymnasium.make("slung/Forest-v0", action=...),
  for each action interface;
- a vector of 64: environment steps per second through SlungVectorEnv(64, action=...).
"""

from __future__ import annotations

import pathlib
import statistics
import time

import gymnasium as gym
import numpy as np

import slung
from slung.envs import SlungVectorEnv

ROOT = pathlib.Path(__file__).resolve().parents[3]


def median_time(f, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        f()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    scenario = slung.Scenario.from_path(ROOT / "scenarios" / "paper-exp3.toml")
    scenario.run()
    run_s = median_time(scenario.run, 21)
    print(f"paper-exp3 scenario.run(): {1e3 * run_s:.2f} ms (median of 21)")

    # A gentle action of each interface (forward, or hovering): episodes last.
    interfaces = {
        "acceleration": np.array([0.3, 0.0, 0.0]),
        "attitude": np.array([0.0, 0.0, 0.05, 0.0]),
        "rotor_forces": np.zeros(4),
    }
    for name, action in interfaces.items():
        env = gym.make("slung/Forest-v0", action=name)
        env.reset(seed=0)

        def single(steps: int = 3000) -> None:
            env.reset(seed=0)
            for _ in range(steps):
                _, _, terminated, truncated, _ = env.step(action)
                if terminated or truncated:
                    env.reset()

        single_s = median_time(single, 7)
        print(f"{name}: one environment: {3000 / single_s:,.0f} steps/s (median of 7 × 3,000 steps)")

        vector = SlungVectorEnv(64, "forest", action=name)
        actions = np.tile(action, (64, 1))

        def batch(steps: int = 300) -> None:
            vector.reset(seed=0)
            for _ in range(steps):
                vector.step(actions)

        vector_s = median_time(batch, 7)
        print(f"{name}: vector of 64: {64 * 300 / vector_s:,.0f} env steps/s (median of 7 × 300 steps)")


if __name__ == "__main__":
    main()
