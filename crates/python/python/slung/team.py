"""Team environments of slung: a team of quadrotors carrying one cable-suspended load, each
vehicle an agent.

``team_parallel_env("TeamHover-v0" | "TeamTransport-v0", **settings)`` is a PettingZoo
``ParallelEnv`` (``pip install "slung[marl]"``; PettingZoo is imported only here, when it is
called); ``TeamEnv(task, **settings)`` is its centralised Gymnasium version, one agent whose
observation is every agent's and whose action is every agent's, concatenated in the team's
order, registered as ``gymnasium.make("slung/TeamHover-v0")`` and ``"slung/TeamTransport-v0"``;
``TeamVectorEnv(num_envs, task, **settings)`` steps ``num_envs`` of those in Rust in one call.

Each episode is a run of the task's team scenario (``scenarios/tasks/team-hover.toml``,
``team-transport.toml``, built in; ``TeamEnvCore.scenario_toml`` with the episode's start
written in) through the same core as ``slung run``: the same team model, loop, forest,
contact and delivery rules (a Rust test flies an episode's actions as the scenario's
open-loop schedules to the same bits).

- ``TeamHover-v0`` (``task="team_hover"``): hold the load at (0, 0, 1.5) m for 15 s from a start
  drawn per episode: the load up to ``initial_offset`` = 1 m away, the team at rest in its cone
  turned about the vertical at random, and tilted about the load by up to
  ``initial_swing_deg`` = 15°, so that the load swings when let go.
- ``TeamTransport-v0`` (``task="team_transport"``): carry the load along y = 0 from x = -3 m to
  x = 23 m, 1.5 m up, through 20 m of seeded forest at 200 trunks/ha (a new forest per
  episode), and hold it at the target: delivered within ``arrival_tolerance`` (0.5 m), slower
  than ``arrival_speed`` (0.5 m/s); 70 s.

The team (the agents, named as the scenario's ``[[vehicles]]``): the file's three AR.Drones
``ahead``, ``left``, ``right`` (0.3 kg load, 0.873 m cables, a 30° cone); ``vehicles=N`` (2 to 6)
for N named ``uav0`` ... ; ``vehicles=[{...}, ...]``, a scenario's ``[[vehicles]]`` array
(``tomllib.load(f)["vehicles"]`` of any team scenario: names, cable lengths, vehicle keys); or
``vehicles="scenarios/coop-three-line.toml"``, the path of a team scenario whose
``[[vehicles]]`` those are; each entry's ``initial`` replaced by the drawn start. ``cable_length`` sets every cable;
``spread_deg`` the cone (30°; unless given, widened so that neighbours are 0.7 m apart: 34.5°,
43°, 53° for 4, 5, 6 vehicles). The other settings are the single-vehicle environments'
(``slung.envs``): ``load_mass``, ``physics_dt``, ``control_rate_hz``, ``time_limit_s``,
``sensing_range``, ``avoidance``, ``cruise_height``; transport's ``forward_speed``,
``arrival_tolerance``, ``arrival_speed``, ``length``, ``width``, ``density_per_ha``,
``min_gap``; a dotted scenario key as it stands; ``action`` and its scales; the reward's
weights; ``nearest_trunks`` (0 for hover, 8 for transport); ``initial_swing_deg``,
``initial_offset``. An unknown setting or a value out of range is a ``ValueError`` naming it
(``slung.ScenarioError`` for one the scenario refuses).

Action of each agent (``Box(-1, 1, (n,))``, held for one 30 Hz control period), by ``action``,
the single vehicle's interfaces with vehicle i's share of the load:

- ``"acceleration"`` (n = 3, the default): vehicle i's commanded acceleration, world frame, as
  a fraction of 3 m/s² (x, y; z on top of hovering), realised by slung's PFL controller of one
  vehicle on vehicle i's state, its cable's pull modelled as the cone's share m_L g / (N cos
  θ); yaw held at 0. The team hovers in its cone on the zero action.
- ``"attitude"`` (n = 4): thrust (its hover thrust in the cone times ``1 + 0.5 a0``), roll and
  pitch (its hover attitude plus 25° ``a1``, ``a2``), yaw (plus pi ``a3``) into vehicle i's
  onboard attitude loop (200 Hz).
- ``"rotor_forces"`` (n = 4): each rotor a quarter of its hover thrust times ``1 + 0.5 a_i``.
- ``"scenario"`` (n = 0): the scenario's load-geometric team law flies (a baseline).

Observation of agent i in a team of N (``Box(-inf, inf, (25 + 6 (N - 1) + 4 K,), float32)``),
world frame, z up, SI units, rad: [0] its height; [1:4] its velocity; [4:7] its roll, pitch,
yaw; [7:10] its body rates; [10:13] its cable's direction (unit, vehicle to load); [13:16] that
direction's rate; [16:19] the load's position minus its own; [19:22] the load's velocity;
[22:25] the target minus the load's position; then, for each other vehicle j = i+1, i+2, ...
(mod N), its position minus agent i's (3) and its velocity minus agent i's (3); then the K =
``nearest_trunks`` trunks nearest the vehicle within ``sensing_range`` (5 m), as ``slung.envs``
has them (dx, dy, surface distance, radius; padded with (0, 0, 5, 0)).

Reward: one team reward a step, every agent's, by the single-vehicle terms and weights: the
swing term on the largest departure of a cable's angle from the vertical from the cone's, the
tilt term on the most tilted vehicle, the clearance term on the smallest clearance of any
vehicle, cable or the load; the task's term on the load (hover: ``reward_position * (1 - d /
10 m) / N`` per step, d its distance from the point; transport: ``reward_progress`` times its
advance along the line over the line's length); ``- reward_collision`` (200) on a crash (any
contact with a trunk or the ground, the load or a vehicle leaving the area, divergence) and
``+ reward_delivery`` (100) on delivery. It ranks as the single vehicle's: delivered >= 163 >
a safe stop >= -35 (hover, holding: >= -15) > a crash <= -86 (hover: <= -100). Every agent
terminates together (delivery, crash) or truncates together (``time_limit_s``); ``info`` has
``time``, ``delivered``, ``collided``, ``out_of_bounds``, ``diverged``, ``swing_deg``,
``tilt_deg``, ``clearance``, ``progress`` and ``target_distance`` (the load's distance from the
target, m).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ._slung import TeamEnvCore, TeamVecEnvCore

__all__ = ["TASKS", "TeamEnv", "TeamVectorEnv", "team_parallel_env"]

#: Each team environment's name and its task.
TASKS = {"TeamHover-v0": "team_hover", "TeamTransport-v0": "team_transport"}


def _task(name: str) -> str:
    """The task of an environment's name (``TeamHover-v0``, ``slung/TeamHover-v0``) or of a
    task's own (``team_hover``)."""
    bare = name.removeprefix("slung/")
    if bare in TASKS:
        return TASKS[bare]
    if bare in TASKS.values():
        return bare
    raise ValueError(f"unknown team environment {name!r} (known: {', '.join(TASKS)})")


def _box(size: int, low: float, high: float, dtype: type) -> spaces.Box:
    return spaces.Box(low, high, shape=(size,), dtype=dtype)


class TeamEnv(gym.Env):
    """The centralised team environment: one agent, its observation every agent's and its
    action every agent's, concatenated in the team's order (see the module doc)."""

    metadata = {"render_modes": []}

    def __init__(self, task: str = "team_hover", **settings: Any) -> None:
        self.task = _task(task)
        self._core = TeamEnvCore(self.task, **settings)
        self.agents = list(self._core.agents)
        n = len(self.agents)
        self.observation_space = _box(n * self._core.observation_size, -np.inf, np.inf, np.float32)
        self.action_space = _box(n * self._core.action_size, -1.0, 1.0, np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        return self._core.reset(seed).reshape(-1), {}

    def step(self, action):
        action = np.asarray(action, dtype=np.float64)
        if action.size != self.action_space.shape[0]:
            raise ValueError(f"an action has {self.action_space.shape[0]} numbers, not {action.size}")
        actions = action.reshape(len(self.agents), self._core.action_size)
        observations, reward, terminated, truncated, info = self._core.step(actions)
        return observations.reshape(-1), reward, terminated, truncated, info


class TeamVectorEnv(VectorEnv):
    """``num_envs`` centralised team environments stepped together in Rust, on all cores, with
    the GIL released (next-step autoreset); environment i is seeded ``seed + i``."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, task: str = "team_hover", **settings: Any) -> None:
        self.num_envs = num_envs
        self._core = TeamVecEnvCore(num_envs, _task(task), **settings)
        n = len(self._core.agents)
        self.single_observation_space = _box(n * self._core.observation_size, -np.inf, np.inf, np.float32)
        self.single_action_space = _box(n * self._core.action_size, -1.0, 1.0, np.float32)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        return self._core.reset(seed), {}

    def step(self, actions):
        actions = np.asarray(actions, dtype=np.float64).reshape(self.action_space.shape)
        return self._core.step(actions)


def team_parallel_env(name: str = "TeamHover-v0", **settings: Any):
    """The PettingZoo ``ParallelEnv`` of the team environment ``name`` (``"TeamHover-v0"`` or
    ``"TeamTransport-v0"``) with ``settings`` (see the module doc): each vehicle an agent, named
    as the scenario's ``[[vehicles]]``. Needs PettingZoo (``pip install "slung[marl]"``)."""
    try:
        from ._parallel import TeamParallelEnv
    except ImportError as error:
        raise ImportError('slung\'s PettingZoo environments need PettingZoo: pip install "slung[marl]"') from error
    return TeamParallelEnv(_task(name), **settings)
