"""Type stubs of the Rust extension `slung._slung` (see the package docstring)."""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import numpy.typing as npt

__version__: str
STATE_COLUMNS: list[str]

class ScenarioError(ValueError):
    """A scenario that does not load."""

    file: str
    line: int | None
    column: int | None
    key: str | None
    message: str

class Scenario:
    """A validated scenario: what a run needs, built and checked once."""

    @staticmethod
    def from_path(path: str | os.PathLike[str]) -> Scenario: ...
    @staticmethod
    def from_toml(text: str, name: str = "<toml>") -> Scenario: ...
    def with_overrides(self, overrides: dict[str, Any]) -> Scenario: ...
    def run(self, seed: int | None = None, log: str | os.PathLike[str] | None = None) -> Run: ...
    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def seed(self) -> int: ...
    @property
    def duration_s(self) -> float: ...
    @property
    def obstacle_count(self) -> int: ...
    @property
    def toml(self) -> str: ...

class Run:
    """One finished run."""

    @property
    def summary(self) -> dict[str, Any]: ...
    @property
    def outcome(self) -> str: ...
    @property
    def state(self) -> dict[str, npt.NDArray[np.float64]]:
        """The logged state, a column each; a team's: `t`, `load_*` and `NAME_x`, `NAME_y`,
        `NAME_z`, `NAME_roll`, `NAME_pitch`, `NAME_yaw`, `NAME_tension` per vehicle."""
        ...
    @property
    def events(self) -> list[dict[str, Any]]: ...

def batch(spec_path: str | os.PathLike[str], threads: int | None = None) -> list[dict[str, Any]]: ...

class EnvCore:
    """The stepping core of one environment."""

    def __init__(self, task: str, **settings: float) -> None: ...
    def reset(self, seed: int | None = None) -> npt.NDArray[np.float32]: ...
    def step(
        self, action: npt.NDArray[np.float64]
    ) -> tuple[npt.NDArray[np.float32], float, bool, bool, dict[str, Any]]: ...
    def render(self, size: int = 256) -> npt.NDArray[np.uint8]: ...
    @property
    def observation_size(self) -> int: ...
    @property
    def control_rate_hz(self) -> float: ...
    @property
    def time_limit_s(self) -> float: ...
    @property
    def scenario_toml(self) -> str: ...
    @property
    def seed(self) -> int: ...

class VecEnvCore:
    """N environments stepped together in Rust."""

    def __init__(self, num_envs: int, task: str, **settings: float) -> None: ...
    def reset(self, seed: int | None = None) -> npt.NDArray[np.float32]: ...
    def step(
        self, actions: npt.NDArray[np.float64]
    ) -> tuple[
        npt.NDArray[np.float32],
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        dict[str, npt.NDArray[Any]],
    ]: ...
    def render(self, index: int = 0, size: int = 256) -> npt.NDArray[np.uint8]: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def observation_size(self) -> int: ...
