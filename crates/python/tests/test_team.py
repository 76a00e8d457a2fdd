"""The team environments: PettingZoo's and Gymnasium's API checkers for every task and action
interface, agents named as the scenario, one core with `slung run`, reproducibility, the
vector env, bad input, and PettingZoo as an optional extra."""

from __future__ import annotations

import subprocess
import sys
import json
import textwrap
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import slung
from conftest import SCENARIOS
from slung.envs import TeamEnv, TeamVectorEnv, team_parallel_env

pettingzoo_test = pytest.importorskip("pettingzoo.test", reason='PettingZoo not installed (pip install "slung[marl]")')

TASKS = ["TeamHover-v0", "TeamTransport-v0"]
INTERFACES = [("acceleration", 3), ("attitude", 4), ("rotor_forces", 4), ("scenario", 0)]


@pytest.mark.parametrize("name", TASKS)
@pytest.mark.parametrize("action, size", INTERFACES)
def test_pettingzoos_parallel_api_test_passes(name, action, size):
    env = team_parallel_env(name, action=action, time_limit_s=3.0)
    assert env.possible_agents == ["ahead", "left", "right"]
    assert env.action_space("left").shape == (size,)
    assert env.observation_space("left").shape == (25 + 6 * 2 + (32 if name == "TeamTransport-v0" else 0),)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the checker warns where the API is bent
        pettingzoo_test.parallel_api_test(env, num_cycles=200)


@pytest.mark.parametrize("name", TASKS)
@pytest.mark.parametrize("action, size", INTERFACES)
def test_the_centralised_env_passes_gymnasiums_checker(name, action, size):
    env = gym.make(f"slung/{name}", action=action, time_limit_s=3.0)
    assert isinstance(env.unwrapped, TeamEnv)
    assert env.action_space.shape == (3 * size,)
    with warnings.catch_warnings():
        # Unbounded observations are deliberate: velocities and rates have no hard limit.
        warnings.filterwarnings("ignore", message=".*Box observation space m.*infinity")
        check_env(env.unwrapped)


@pytest.mark.parametrize("action, size", [i for i in INTERFACES if i[1] > 0])
def test_the_zero_action_holds_the_team_in_every_interface(action, size):
    # From the start at rest in the cone (no offset, no swing), every interface hovers.
    env = team_parallel_env("TeamHover-v0", action=action, initial_offset=0.0, initial_swing_deg=0.0)
    env.reset(seed=0)
    for _ in range(60):
        _, rewards, terminations, _, infos = env.step({a: np.zeros(size) for a in env.agents})
        assert not any(terminations.values()), infos
    assert infos["ahead"]["target_distance"] < 0.05


def test_agents_are_named_as_the_scenarios_vehicles_for_every_team_size():
    for n in range(2, 7):
        env = team_parallel_env("TeamHover-v0", vehicles=n)
        observations, _ = env.reset(seed=1)
        assert env.possible_agents == [f"uav{i}" for i in range(n)]
        assert all(o.shape == (25 + 6 * (n - 1),) for o in observations.values())
    # Any team scenario's [[vehicles]] array: its names, its cables.
    tomllib = pytest.importorskip("tomllib")  # Python 3.11 on
    vehicles = tomllib.loads((SCENARIOS / "coop-three-line.toml").read_text())["vehicles"]
    env = team_parallel_env("TeamTransport-v0", vehicles=vehicles, cable_length=1.0)
    assert env.possible_agents == ["ahead", "left", "right"]
    assert "cable_length = 1.0" in env.core.scenario_toml
    # Or the scenario file's path.
    env = team_parallel_env("TeamHover-v0", vehicles=str(SCENARIOS / "coop-three-trunks.toml"), load_mass=0.01)
    assert env.possible_agents == ["ahead", "middle", "behind"]


def test_the_same_seed_flies_the_same_episode_and_another_seed_another():
    def rollout(seed):
        env = team_parallel_env("TeamTransport-v0")
        observations, _ = env.reset(seed=seed)
        trace = [np.stack(list(observations.values()))]
        rng = np.random.default_rng(0)
        for _ in range(40):
            actions = {a: rng.uniform(-0.2, 0.2, size=3) for a in env.agents}
            observations, rewards, *_ = env.step(actions)
            trace.append(np.stack(list(observations.values())))
            if not env.agents:
                break
        return np.stack(trace)

    np.testing.assert_array_equal(rollout(5), rollout(5))
    assert not np.array_equal(rollout(5), rollout(6))


def test_an_episode_flown_by_the_team_law_is_the_slung_run_of_its_scenario(slung_cli, tmp_path):
    # One core: the episode's scenario (its drawn start written in), run by `slung run` with
    # the episode's seed, ends as the episode did.
    env = team_parallel_env("TeamHover-v0", action="scenario", time_limit_s=5.0)
    env.reset(seed=3)
    while env.agents:
        _, _, _, truncations, infos = env.step({a: np.zeros(0) for a in env.agents})
    assert all(truncations.values())
    path = tmp_path / "episode.toml"
    path.write_text(env.core.scenario_toml)
    out = tmp_path / "summary.json"
    done = subprocess.run(
        [slung_cli, "run", str(path), "--seed", str(env.core.seed), "--summary", str(out), "-q"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    summary = json.loads(out.read_text())
    assert summary == env.core.summary
    # The load's place at the end is the same to the bit: the run's team law held it there.
    assert summary["simulated_time_s"] == pytest.approx(infos["ahead"]["time"], abs=1e-12)


def test_the_vector_env_equals_centralised_envs_stepped_alike():
    n, seed, steps = 3, 7, 150
    vector = TeamVectorEnv(n, "TeamHover-v0", time_limit_s=1.0)
    singles = [TeamEnv("TeamHover-v0", time_limit_s=1.0) for _ in range(n)]
    v_obs, _ = vector.reset(seed=seed)
    np.testing.assert_array_equal(v_obs, np.stack([env.reset(seed=seed + i)[0] for i, env in enumerate(singles)]))
    rng = np.random.default_rng(0)
    ended = [False] * n
    episodes = 0
    for _ in range(steps):
        actions = rng.uniform(-0.3, 0.3, size=(n, 9))
        v_obs, v_rew, v_term, v_trunc, _ = vector.step(actions)
        for i, env in enumerate(singles):
            if ended[i]:
                obs, rew, term, trunc = env.reset()[0], 0.0, False, False
                episodes += 1
            else:
                obs, rew, term, trunc, _ = env.step(actions[i])
            ended[i] = term or trunc
            np.testing.assert_array_equal(v_obs[i], obs)
            assert (v_rew[i], v_term[i], v_trunc[i]) == (rew, term, trunc)
    assert episodes >= n, "every environment went through an autoreset"
    envs = gym.make_vec("slung/TeamTransport-v0", num_envs=2, vectorization_mode="vector_entry_point")
    assert isinstance(envs.unwrapped, TeamVectorEnv)


def test_bad_input_is_a_clear_error_not_a_crash():
    with pytest.raises(ValueError, match="unknown team environment 'TeamFly-v0'"):
        team_parallel_env("TeamFly-v0")
    with pytest.raises(ValueError, match=r"`vehicles`: = 7: a whole number from 2 to 6"):
        team_parallel_env("TeamHover-v0", vehicles=7)
    with pytest.raises(ValueError, match=r"`warp_speed`: unknown setting"):
        team_parallel_env("TeamHover-v0", warp_speed=1)
    with pytest.raises(ValueError, match=r"`density_per_ha`: a setting of the team_transport task"):
        team_parallel_env("TeamHover-v0", density_per_ha=100)
    with pytest.raises(slung.ScenarioError, match=r"load_mass=-1.*`load.mass`"):
        team_parallel_env("TeamHover-v0", load_mass=-1.0)
    env = team_parallel_env("TeamHover-v0")
    env.reset(seed=0)
    zero = {a: np.zeros(3) for a in env.agents}
    with pytest.raises(ValueError, match="'left': an action has 3 numbers, not 2"):
        env.step({**zero, "left": np.zeros(2)})
    with pytest.raises(ValueError, match=r"missing \['right'\]"):
        env.step({a: zero[a] for a in ("ahead", "left")})
    with pytest.raises(ValueError, match="not finite"):
        env.step({**zero, "right": np.array([0.0, np.nan, 0.0])})
    centralised = TeamEnv("TeamHover-v0")
    centralised.reset(seed=0)
    with pytest.raises(ValueError, match="an action has 9 numbers, not 3"):
        centralised.step(np.zeros(3))


def test_team_parallel_env_without_pettingzoo_says_how_to_install_it():
    # `import slung` and the centralised env never need PettingZoo; the parallel env says
    # which extra brings it.
    code = textwrap.dedent(
        """
        import sys

        class Missing:
            def find_spec(self, name, path=None, target=None):
                if name.partition(".")[0] == "pettingzoo":
                    raise ModuleNotFoundError(f"No module named {name!r} (blocked)", name=name)
                return None

        sys.meta_path.insert(0, Missing())
        import gymnasium
        import slung

        env = gymnasium.make("slung/TeamHover-v0")
        env.reset(seed=0)
        env.step(env.action_space.sample())
        try:
            slung.envs.team_parallel_env("TeamHover-v0")
        except ImportError as error:
            assert 'pip install "slung[marl]"' in str(error), error
        else:
            raise AssertionError("no ImportError")
        """
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
