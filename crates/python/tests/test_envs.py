"""The Gymnasium environments: the API checker, rollouts, physics sense, the vector env."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import slung  # noqa: F401  (registers the environments)
from slung._slung import EnvCore
from slung.envs import SlungEnv, SlungVectorEnv


@pytest.mark.parametrize("env_id, colours", [("slung/Forest-v0", 5), ("slung/Hover-v0", 3)])
def test_the_gymnasium_checker_passes(env_id, colours):
    env = gym.make(env_id, render_mode="rgb_array")
    with warnings.catch_warnings():
        # Unbounded observations are deliberate: velocities and rates have no hard limit.
        warnings.filterwarnings("ignore", message=".*Box observation space m.*infinity")
        check_env(env.unwrapped)
    frame = env.unwrapped.render()
    assert frame.shape == (256, 256, 3) and frame.dtype == np.uint8
    # Background, vehicle, load; in the forest also the line and the trunks within the 12 m
    # window around the start (a forest has none there about one time in four: look at a few).
    seen = []
    for seed in range(8):
        env.unwrapped.reset(seed=seed)
        seen.append(len(np.unique(env.unwrapped.render().reshape(-1, 3), axis=0)))
    assert max(seen) >= colours, f"the top view draws what it shows: {seen} colours"


INTERFACES = [("acceleration", 3), ("attitude", 4), ("rotor_forces", 4), ("scenario", 0)]


@pytest.mark.parametrize("task", ["forest", "hover"])
@pytest.mark.parametrize("action, size", INTERFACES)
def test_every_task_and_action_interface_passes_the_gymnasium_checker(task, action, size):
    env = SlungEnv(task, action=action)
    assert env.action_space.shape == (size,)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*Box observation space m.*infinity")
        check_env(env)
    obs, _ = env.reset(seed=0)
    # The zero action hovers, near enough, in every interface: a second later still flying.
    for _ in range(30):
        obs, _, terminated, _, info = env.step(np.zeros(size))
        assert not terminated, info


@pytest.mark.parametrize("task", ["forest", "hover"])
@pytest.mark.parametrize("action, size", [i for i in INTERFACES if i[1] > 0])
def test_stable_baselines3_check_env_passes(task, action, size):
    sb3 = pytest.importorskip("stable_baselines3.common.env_checker", reason="stable-baselines3 not installed")
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*Box observation space m.*infinity")
        sb3.check_env(SlungEnv(task, action=action), warn=True)


def test_a_random_policy_rollout_ends():
    env = gym.make("slung/Forest-v0")
    env.action_space.seed(0)
    _, _ = env.reset(seed=0)
    limit = int(env.unwrapped._core.time_limit_s * env.unwrapped._core.control_rate_hz) + 1
    for steps in range(1, limit + 1):
        _, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert np.isfinite(reward)
        if terminated or truncated:
            break
    assert terminated or truncated, f"no end after {steps} steps"
    assert steps <= limit
    with pytest.raises(RuntimeError, match="reset"):
        env.step(env.action_space.sample())


def test_the_same_seed_grows_the_same_forest_and_another_seed_another():
    env = SlungEnv("forest")
    a, _ = env.reset(seed=7)
    b, _ = env.reset(seed=7)
    c, _ = env.reset(seed=8)
    np.testing.assert_array_equal(a, b)
    trunks = slice(19, None)
    assert not np.array_equal(a[trunks], c[trunks]) or env._core.observation_size == 19


def test_flying_the_line_makes_progress_and_a_swing_damping_policy_damps_the_swing():
    # A controller of our own, through the action: accelerate to 1 m/s, then hold the speed.
    env = SlungEnv("forest", density_per_ha=0.0)
    observation, _ = env.reset(seed=1)
    total, progress = 0.0, 0.0
    for _ in range(150):  # 5 s
        speed = observation[1]
        observation, reward, terminated, truncated, info = env.step(np.array([np.clip(1.0 - speed, -1, 1), 0.0, 0.0]))
        total += reward
        progress = info["progress"]
        assert not terminated
    # 1 m/s reached within about a second: a little over 4 m in 5 s.
    assert 3.8 < progress < 5.0
    # The progress term pays 100 for the whole 36 m line (30 m of forest and 3 m either side),
    # the shaping terms next to nothing at 1 m/s in still air.
    assert total == pytest.approx(100.0 * progress / 36.0, abs=0.5)

    def swing_after(policy, seconds=10.0):
        hover = SlungEnv("hover")
        observation, _ = hover.reset(seed=5)
        swings = []
        for _ in range(int(30 * seconds)):
            observation, _, terminated, _, info = hover.step(policy(observation))
            swings.append(info["swing_deg"])
            assert not terminated
        return max(swings[:30]), max(swings[-30:])

    # Zero acceleration: the load compensation holds the vehicle nearly still, and the load
    # goes on swinging; only slowly does the swing fade (measured 22.7° to 6.9° in 10 s: the
    # cancellation holds at the 30 Hz ticks, and between them the vehicle gives a little).
    start, end = swing_after(lambda o: np.zeros(3))
    zero_end = end
    assert start > 20.0 and end > 0.2 * start
    # The PFL's own swing law as a policy (observation 13:16 is ṅ, 10:13 is n): it damps.
    l = 0.505

    def damping(o):
        a = 3.0 * np.tanh(0.954 * l * o[13:15]) + 2.0 * np.tanh(1.145 * l * o[10:12])
        return np.array([a[0] / 3.0, a[1] / 3.0, 0.0])

    # Measured 0.03° at the end, from the same 22.7°.
    start, end = swing_after(damping)
    assert start > 20.0 and end < 0.01 * start and end < 0.05 * zero_end


def test_the_vector_env_equals_single_envs_stepped_alike():
    n, seed, steps = 4, 11, 700
    vector = SlungVectorEnv(n, "forest", time_limit_s=4.0)
    singles = [SlungEnv("forest", time_limit_s=4.0) for _ in range(n)]
    v_obs, _ = vector.reset(seed=seed)
    s_obs = np.stack([env.reset(seed=seed + i)[0] for i, env in enumerate(singles)])
    np.testing.assert_array_equal(v_obs, s_obs)
    rng = np.random.default_rng(0)
    ended = [False] * n
    episodes = 0
    for _ in range(steps):
        actions = rng.uniform(-1, 1, size=(n, 3))
        v_obs, v_rew, v_term, v_trunc, _ = vector.step(actions)
        for i, env in enumerate(singles):
            if ended[i]:
                # Next-step autoreset: the step after an episode's end starts the next one.
                obs, rew, term, trunc = env.reset()[0], 0.0, False, False
                episodes += 1
            else:
                obs, rew, term, trunc, _ = env.step(actions[i])
            ended[i] = term or trunc
            np.testing.assert_array_equal(v_obs[i], obs)
            assert (v_rew[i], v_term[i], v_trunc[i]) == (rew, term, trunc)
    assert episodes >= n, "every sub-environment went through an autoreset"


def test_gymnasium_make_vec_uses_the_rust_vector_env():
    envs = gym.make_vec("slung/Hover-v0", num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(envs.unwrapped, SlungVectorEnv)
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (3, envs.single_observation_space.shape[0])
    obs, rewards, terminations, truncations, infos = envs.step(np.zeros((3, 3)))
    assert rewards.shape == (3,) and infos["swing_deg"].shape == (3,)
    assert obs in envs.observation_space


def test_a_forest_too_dense_to_grow_is_a_value_error_naming_the_density():
    with pytest.raises(ValueError, match=r"20000 trunks/ha .* fitted"):
        EnvCore("forest", density_per_ha=20000)


def test_an_episode_flown_by_the_scenario_controller_is_the_run_of_its_scenario():
    # One core: the episode's scenario, run by slung with the episode's seed, ends the same way.
    core = EnvCore("forest", action="scenario", density_per_ha=1000, time_limit_s=30)
    core.reset(seed=3)
    while True:
        _, _, terminated, truncated, info = core.step(np.zeros(0))
        if terminated or truncated:
            break
    assert info["collided"]
    run = slung.Scenario.from_toml(core.scenario_toml).run(seed=core.seed)
    assert run.outcome == "collided"
    assert run.summary["simulated_time_s"] == pytest.approx(info["time"], abs=1e-9)


def test_a_delivered_episodes_summary_says_delivered_not_interrupted():
    # Regression (issue #37): the episode ended on a delivery rule of the environment's own
    # while the run flew on, and its summary said "interrupted". The run now judges.
    core = EnvCore("forest", action="scenario", avoidance="anticipating")
    core.reset(seed=0)
    while True:
        _, reward, terminated, truncated, info = core.step(np.zeros(0))
        if terminated or truncated:
            break
    assert terminated and info["delivered"] and reward > 100.0
    assert core.summary["outcome"] == "delivered" and core.summary["reason"] is None


def test_settings_are_overrides_of_the_task_scenario_and_errors_name_the_keyword():
    core = EnvCore("forest", load_mass=0.1, length=20, swing_damping=True, **{"mission.forward_acceleration": 0.4})
    scenario = slung.Scenario.from_toml(core.scenario_toml)
    assert "mass = 0.1" in core.scenario_toml and "forward_acceleration = 0.4" in core.scenario_toml
    assert "swing_feedback = true" in core.scenario_toml and scenario.name == "env-forest"
    assert core.time_limit_s == 60.0 and core.control_rate_hz == pytest.approx(30.0)
    with pytest.raises(ValueError, match=r"^`lenght`: unknown setting \(the forest task's: action, "):
        EnvCore("forest", lenght=20)
    with pytest.raises(ValueError, match=r"^`length`: a setting of the forest task, not of the hover task$"):
        EnvCore("hover", length=20)
    with pytest.raises(slung.ScenarioError, match=r"load_mass=nan: `load.mass`: NaN is invalid") as error:
        SlungEnv("forest", load_mass=float("nan"))
    assert error.value.key == "load.mass" and isinstance(error.value, ValueError)
    with pytest.raises(ValueError, match=r"^`action`: = \"thrust\": one of acceleration, attitude"):
        gym.make("slung/Hover-v0", action="thrust")
