"""Trains stable-baselines3's PPO, default settings, on a slung environment and compares it with
a scripted policy on held-out episodes.

    python crates/python/examples/train_ppo.py hover  --steps 500000  --out out/train-hover
    python crates/python/examples/train_ppo.py forest --steps 5000000 --out out/train-forest

Needs ``pip install stable-baselines3 matplotlib`` beside slung. Training episodes are seeded
from 0 up (each of the ``--envs`` copies its own stream); the evaluation episodes, every
``--eval-every`` steps and at the end, are seeds from 1,000,000 up, which training never draws:
held-out forests (forest) or initial swings (hover). The scripted policies, flown on the same
held-out seeds, are the baselines: hover, a PD law holding the point; forest, a PD law flying
the line straight at the task's speed and stopping at the target, blind to the trunks.

Writes ``curve.csv`` (steps, wall-clock minutes, mean return, fraction delivered, of PPO's
deterministic policy) and ``curve.png`` (the learning curve against the scripted baseline) to
``--out``, and prints both policies' final figures.
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import gymnasium
import numpy as np

import slung  # noqa: F401  (registers the environments)

HELD_OUT = 1_000_000


def scripted(task: str):
    """The scripted baseline's action for an observation (acceleration interface).

    Observation layout (slung.envs): 0 height, 1-3 velocity, 4-6 roll pitch yaw, 7-9 body
    rates, 10-15 cable direction and rate, 16-18 target minus position.
    """

    def act(obs: np.ndarray) -> np.ndarray:
        velocity, to_target = obs[1:4], obs[16:19]
        if task == "hover":
            command = 2.0 * to_target - 2.5 * velocity
        else:
            speed = min(1.0, 0.5 * max(to_target[0], 0.0))
            command = np.array(
                [
                    2.0 * (speed - velocity[0]),
                    2.0 * to_target[1] - 2.5 * velocity[1],
                    2.0 * to_target[2] - 2.5 * velocity[2],
                ]
            )
        return np.clip(command / 3.0, -1.0, 1.0)

    return act


def evaluate(env_id: str, policy, episodes: int) -> tuple[float, float]:
    """Mean return and fraction delivered over the held-out seeds."""
    env = gymnasium.make(env_id)
    returns, delivered = [], 0
    for k in range(episodes):
        obs, _ = env.reset(seed=HELD_OUT + k)
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, info = env.step(policy(obs))
            total += reward
            done = terminated or truncated
        returns.append(total)
        delivered += bool(info["delivered"])
    return float(np.mean(returns)), delivered / episodes


def write_curve(out: Path, curve, baseline, env_id: str, episodes: int) -> None:
    """curve.csv and curve.png so far (rewritten after every evaluation, so a run stopped early
    keeps its curve)."""
    with open(out / "curve.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["steps", "minutes", "mean_return", "delivered"])
        writer.writerows(curve)
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot([c[0] for c in curve], [c[2] for c in curve], "o-", label="PPO (deterministic)")
    ax.axhline(baseline[0], color="k", linestyle="--", label="scripted")
    ax.set_xlabel("environment steps")
    ax.set_ylabel(f"mean return, {episodes} held-out episodes")
    ax.set_title(env_id)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "curve.png", dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("task", choices=["hover", "forest"])
    parser.add_argument("--steps", type=int, default=500_000)
    parser.add_argument("--envs", type=int, default=8)
    parser.add_argument("--eval-every", type=int, default=100_000)
    parser.add_argument("--eval-episodes", type=int, default=20)
    parser.add_argument("--out", type=Path, default=Path("out/train"))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env

    env_id = "slung/Hover-v0" if args.task == "hover" else "slung/Forest-v0"
    args.out.mkdir(parents=True, exist_ok=True)
    baseline = evaluate(env_id, scripted(args.task), args.eval_episodes)
    print(f"scripted: mean return {baseline[0]:.1f}, delivered {baseline[1]:.0%}", flush=True)

    curve: list[tuple[int, float, float, float]] = []
    started = time.perf_counter()

    class Evaluate(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps % args.eval_every < args.envs:
                self.record()
            return True

        def record(self) -> None:
            model = self.model

            def policy(obs):
                return model.predict(obs, deterministic=True)[0]

            mean, delivered = evaluate(env_id, policy, args.eval_episodes)
            minutes = (time.perf_counter() - started) / 60
            curve.append((self.num_timesteps, minutes, mean, delivered))
            write_curve(args.out, curve, baseline, env_id, args.eval_episodes)
            print(f"{self.num_timesteps:>9} steps, {minutes:5.1f} min: return {mean:8.1f}, delivered {delivered:.0%}", flush=True)

    vec = make_vec_env(env_id, n_envs=args.envs, seed=args.seed)
    model = PPO("MlpPolicy", vec, seed=args.seed, verbose=0)
    callback = Evaluate()
    model.learn(total_timesteps=args.steps, callback=callback)
    if not curve or curve[-1][0] != model.num_timesteps:
        callback.record()

    final = curve[-1]
    print(
        f"PPO after {final[0]} steps ({final[1]:.1f} min): mean return {final[2]:.1f}, delivered {final[3]:.0%}; "
        f"scripted: {baseline[0]:.1f}, {baseline[1]:.0%}"
    )


if __name__ == "__main__":
    main()
