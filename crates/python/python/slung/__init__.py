"""slung: a quadrotor carrying a cable-suspended load through a forest of tree trunks.

The simulator is Rust (the same code as the ``slung`` command line); this package drives it
from Python:

- ``Scenario.from_path(path)`` / ``Scenario.from_toml(text)`` read and validate a scenario;
  ``scenario.with_overrides({"mission.forward_speed": 0.6})`` varies it by dotted keys.
- ``scenario.run(seed=None, log=None)`` returns a ``Run``: ``run.summary`` (dict),
  ``run.state`` (dict of numpy arrays, the columns of ``slung export --csv``), ``run.events``.
- ``batch(spec_path, threads=None)`` runs a batch file on Rust threads, as ``slung batch``.
- Gymnasium environments, registered on import: ``gymnasium.make("slung/Forest-v0")`` and
  ``gymnasium.make("slung/Hover-v0")``; ``slung.envs.SlungVectorEnv`` steps N of them in one
  call. See ``slung.envs`` for the action, observation and reward.
- Team environments, each vehicle an agent: ``slung.envs.team_parallel_env("TeamHover-v0")``
  (PettingZoo's Parallel API, ``pip install "slung[marl]"``) and, centralised,
  ``gymnasium.make("slung/TeamHover-v0")``, ``"slung/TeamTransport-v0"``; see ``slung.team``.

Units are SI (m, s, kg, N, rad; the summary gives angles in degrees), world frame z up.
"""

from ._slung import STATE_COLUMNS, Run, Scenario, ScenarioError, __version__, batch
from . import envs, team

__all__ = ["STATE_COLUMNS", "Run", "Scenario", "ScenarioError", "__version__", "batch", "envs", "team"]


def _register() -> None:
    import gymnasium

    for env_id, task in (("slung/Forest-v0", "forest"), ("slung/Hover-v0", "hover")):
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id,
                entry_point="slung.envs:SlungEnv",
                vector_entry_point="slung.envs:SlungVectorEnv",
                kwargs={"task": task},
            )
    for name, task in team.TASKS.items():
        env_id = f"slung/{name}"
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id,
                entry_point="slung.team:TeamEnv",
                vector_entry_point="slung.team:TeamVectorEnv",
                kwargs={"task": task},
            )


_register()
