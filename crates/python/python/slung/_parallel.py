"""The PettingZoo ``ParallelEnv`` of a team task (``slung.team.team_parallel_env`` makes it;
this module alone imports PettingZoo, so that ``import slung`` never needs it)."""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from ._slung import TeamEnvCore


class TeamParallelEnv(ParallelEnv):
    """A team task with every vehicle an agent (see ``slung.team`` for the observation, action
    and reward). Every agent gets the team's reward; all end together, on the same step.
    ``state()`` is every agent's observation, concatenated in the team's order (for a
    centralised critic)."""

    metadata = {"render_modes": [], "name": "slung_team_v0", "is_parallelizable": True}

    def __init__(self, task: str, **settings: Any) -> None:
        self.task = task
        self._core = TeamEnvCore(task, **settings)
        self.possible_agents = list(self._core.agents)
        self.agents: list[str] = []
        self._observation_space = spaces.Box(
            -np.inf, np.inf, shape=(self._core.observation_size,), dtype=np.float32
        )
        self._action_space = spaces.Box(-1.0, 1.0, shape=(self._core.action_size,), dtype=np.float32)
        self.state_space = spaces.Box(
            -np.inf, np.inf, shape=(len(self.possible_agents) * self._core.observation_size,), dtype=np.float32
        )
        self._last = np.zeros(self.state_space.shape, dtype=np.float32)

    # One space for every agent: the same object each call, as PettingZoo asks.
    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent: str) -> spaces.Box:
        return self._observation_space

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent: str) -> spaces.Box:
        return self._action_space

    @property
    def core(self) -> TeamEnvCore:
        """The Rust core (its ``summary``, ``scenario_toml``, ``seed``, ``target``)."""
        return self._core

    def _by_agent(self, rows: np.ndarray) -> dict[str, np.ndarray]:
        self._last = rows.reshape(-1)
        return {agent: rows[i] for i, agent in enumerate(self.possible_agents)}

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        self.agents = list(self.possible_agents)
        observations = self._by_agent(self._core.reset(seed))
        return observations, {agent: {} for agent in self.agents}

    def step(self, actions: dict[str, Any]):
        if not self.agents:
            raise RuntimeError("the episode has ended: call reset() first")
        missing = [agent for agent in self.possible_agents if agent not in actions]
        unknown = [agent for agent in actions if agent not in self.possible_agents]
        if missing or unknown:
            raise ValueError(f"actions must name every agent once: missing {missing}, unknown {unknown}")
        size = self._core.action_size
        rows = []
        for agent in self.possible_agents:
            action = np.asarray(actions[agent], dtype=np.float64).reshape(-1)
            if action.size != size:
                raise ValueError(f"agent {agent!r}: an action has {size} numbers, not {action.size}")
            rows.append(action)
        matrix = np.stack(rows) if size > 0 else np.zeros((len(rows), 0))
        observations, reward, terminated, truncated, info = self._core.step(matrix)
        agents = self.possible_agents
        result = (
            self._by_agent(observations),
            dict.fromkeys(agents, reward),
            dict.fromkeys(agents, terminated),
            dict.fromkeys(agents, truncated),
            {agent: dict(info) for agent in agents},
        )
        if terminated or truncated:
            self.agents = []
        return result

    def state(self) -> np.ndarray:
        return self._last.copy()

    def render(self) -> None:
        return None

    def close(self) -> None:
        pass
