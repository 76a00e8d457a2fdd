"""Gymnasium environments of slung: the quadrotor and its slung load, flown by a policy.

``SlungEnv(task="forest" | "hover", render_mode=None, **settings)`` is one environment and
``SlungVectorEnv(num_envs, task, **settings)`` steps ``num_envs`` of them in Rust in one call
(next-step autoreset, Gymnasium's default). Both are registered as ``slung/Forest-v0`` and
``slung/Hover-v0``.

A task is a scenario file (``scenarios/tasks/forest.toml``, ``hover.toml``, built in) plus the
settings. A setting that is a scenario parameter is an override of that file by dotted key,
checked by the scenario: ``load_mass`` sets ``load.mass``, ``cable_length`` ``load.cable_length``,
``physics_dt`` ``physics.dt``, ``control_rate_hz`` ``controller.rate_hz``, ``time_limit_s``
``duration_s``, ``swing_damping`` ``controller.pfl.swing_feedback``, ``sensing_range``
``avoidance.sensing_range``, ``avoidance`` ``avoidance.kind``, ``cruise_height`` the mission's (or
the hover point's) height and the start's; the forest task's ``forward_speed``,
``arrival_tolerance``, ``arrival_speed``, ``density_per_ha``, ``min_gap``, ``length`` and ``width``
set ``mission.*``, ``success.*`` and ``forest.*`` (docs/learning.md has the table). A key of the
scenario itself is a setting too: ``SlungEnv("forest", **{"mission.forward_acceleration":
0.5})``. The environment's own settings are ``action`` and its scales, the reward's weights,
``nearest_trunks`` and ``initial_swing_deg``. An unknown setting raises ``ValueError`` naming it;
one the scenario refuses raises ``slung.ScenarioError`` (a ``ValueError``) naming the key and the
setting as given (``load_mass=nan: `load.mass`: ...``); a forest too dense to grow names the
density and how many trunks fitted.

Action (``Box(-1, 1, (n,))``), held for one controller period (30 Hz) while the physics runs
at 1 kHz, by the ``action`` setting; each hovers, near enough, on the zero action:

- ``"acceleration"`` (n = 3, the default): the vehicle's commanded acceleration in the world
  frame (x, y, z up), as a fraction of ``max_horizontal_acceleration`` and
  ``max_vertical_acceleration`` (3 m/s² each). slung's PFL controller realises it (thrust and
  attitude, the load's pull cancelled, yaw held along the line, tilt limited to 25°). Damping
  the swing is the policy's job: the controller's own swing feedback is off unless
  ``swing_damping=1``.
- ``"attitude"`` (n = 4): the drone as flown. Thrust (hovering thrust times
  ``1 + thrust_range * a0``, ``thrust_range`` = 0.5), roll and pitch (``max_tilt_deg * a1``,
  ``a2``, 25°) and yaw (the line's plus ``pi * a3``) into the onboard attitude loop (200 Hz).
- ``"rotor_forces"`` (n = 4): each rotor's force, a quarter of the hovering thrust times
  ``1 + thrust_range * a_i``.
- ``"scenario"`` (n = 0): the action is ignored and the task scenario's own PFL controller
  flies the mission (a baseline); with ``avoidance="anticipating"`` it flies the forest with
  slung's field and delivers.

Each episode is a run of the task's scenario with the settings (``EnvCore.scenario_toml``, the
episode's forest seed or initial swing drawn in), flown by the same core as ``slung run``: the
same model, controller, forest generator, contact and delivery rules. Its end is the run's
(``EnvCore.summary``, as ``Run.summary``: ``delivered``, ``collided``, ...).

Observation (``Box(-inf, inf, (19 + 4 K,), float32)``, K = ``nearest_trunks`` = 8): height;
velocity (3); roll, pitch, yaw relative to the line; body rates (3); cable direction and its
rate (3 + 3); target minus position (3); the K nearest trunks within ``sensing_range`` (5 m),
nearest first, as (dx, dy, surface distance, radius), padded with (0, 0, 5, 0).

Reward, with keyword weights, each what its term can add to or take from a whole episode (N
the steps in ``time_limit_s``; the shaping terms capped at 1 per step). Forest:
``reward_progress * dx / L`` per step (100 for flying the whole line, paid back when flying
back), ``- (reward_swing * min((swing/15°)², 1) + reward_tilt * min((tilt/25°)², 1) +
reward_clearance * max(0, 1 - clearance/clearance_margin)) / N`` (10, 5, 20; the clearance of
the scenario's bodies), ``+ reward_delivery`` (100) when the run delivers (within
``arrival_tolerance`` of the target, slower than ``arrival_speed``), ``- reward_collision`` (200)
on contact (trunks, or the ground at z = 0), leaving the area or divergence. Hover:
``reward_position * (1 - |p - p_hover| / 10 m) / N`` per step (100 for holding the point
throughout) with the same swing and tilt terms, ``- reward_collision`` on a crash. So a delivery
scores at least 163, an episode that stays safely in place at least -35, and one that crashes
at most -86 (hover: holding >= -15, crashing <= -100). Terminated on delivery, contact, leaving
the area or divergence; truncated at ``time_limit_s`` (60 s forest, 15 s hover).
``reset(seed=...)`` grows a new seeded forest (hover: a new initial swing).

Teams: ``team_parallel_env("TeamHover-v0" | "TeamTransport-v0", **settings)`` is a PettingZoo
``ParallelEnv`` of a team, each vehicle an agent (``pip install "slung[marl]"``), and
``TeamEnv`` its centralised Gymnasium version (``slung/TeamHover-v0``,
``slung/TeamTransport-v0``); ``slung.team`` has their observation, action and reward.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ._slung import EnvCore, VecEnvCore
from .team import TeamEnv, TeamVectorEnv, team_parallel_env

__all__ = ["SlungEnv", "SlungVectorEnv", "TeamEnv", "TeamVectorEnv", "team_parallel_env"]

_RENDER_FPS = 30


def _spaces(observation_size: int, action_size: int) -> tuple[spaces.Box, spaces.Box]:
    observation = spaces.Box(-np.inf, np.inf, shape=(observation_size,), dtype=np.float32)
    # float32, as learners expect (stable-baselines3's checker asks for it); the core flies f64.
    action = spaces.Box(-1.0, 1.0, shape=(action_size,), dtype=np.float32)
    return observation, action


class SlungEnv(gym.Env):
    """One slung environment (see the module doc for action, observation and reward)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": _RENDER_FPS}

    def __init__(self, task: str = "forest", render_mode: str | None = None, **settings: Any) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r} is not one of {self.metadata['render_modes']}")
        self.task = task
        self.render_mode = render_mode
        self._core = EnvCore(task, **settings)
        self.observation_space, self.action_space = _spaces(self._core.observation_size, self._core.action_size)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        # The forest and the initial swing come from the core's own seeded stream, so that a
        # vector of these environments draws the same episodes.
        observation = self._core.reset(seed)
        return observation, {}

    def step(self, action):
        action = np.asarray(action, dtype=np.float64).reshape(self.action_space.shape)
        return self._core.step(action)

    def render(self):
        if self.render_mode == "rgb_array":
            return self._core.render(256)
        return None


class SlungVectorEnv(VectorEnv):
    """``num_envs`` slung environments stepped together in Rust, on all cores, with the GIL
    released; sub-environment i is seeded ``seed + i``. Equal, step for step, to ``num_envs``
    ``SlungEnv`` stepped alike with next-step autoreset."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": _RENDER_FPS, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, task: str = "forest", render_mode: str | None = None, **settings: Any) -> None:
        self.num_envs = num_envs
        self.render_mode = render_mode
        self._core = VecEnvCore(num_envs, task, **settings)
        self.single_observation_space, self.single_action_space = _spaces(
            self._core.observation_size, self._core.action_size
        )
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        return self._core.reset(seed), {}

    def step(self, actions):
        actions = np.asarray(actions, dtype=np.float64).reshape(self.action_space.shape)
        return self._core.step(actions)

    def render(self):
        if self.render_mode == "rgb_array":
            return self._core.render(0, 256)
        return None
