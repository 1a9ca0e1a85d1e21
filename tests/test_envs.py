"""vip/Balance-v0: API contract, determinism per seed, Eq.-1 reward by hand, same physics as the engine."""
import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import vip.envs
from vip.sim import physics


def test_registered_on_import_and_check_env_clean():
    assert vip.envs.ENV_ID in gym.registry
    env = gym.make(vip.envs.ENV_ID)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []
    assert env.observation_space.dtype == np.float32
    assert env.action_space.shape == (1,) and env.action_space.low[0] == -1 and env.action_space.high[0] == 1


def _rollout(seed: int, n: int = 300):
    env = gym.make(vip.envs.ENV_ID)
    obs, _ = env.reset(seed=seed)
    actions = np.random.default_rng(123).uniform(-1, 1, size=(n, 1)).astype(np.float32)
    out = [obs]
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        out.append(np.append(obs, [r, term, trunc]))
        if term or trunc:
            obs, _ = env.reset()
            out.append(obs)
    return np.concatenate(out)


def test_equal_seeds_equal_episodes():
    a, b, c = _rollout(7), _rollout(7), _rollout(8)
    assert np.array_equal(a, b)
    assert not np.array_equal(a[:3], c[:3])


def test_start_distribution_within_60_deg_and_300_deg_s():
    env = vip.envs.BalanceEnv()
    starts = []
    for s in range(200):
        env.reset(seed=s)
        starts.append((env.theta_rad, env.omega_rad_s))
    th, om = np.degrees(np.array(starts)).T
    assert np.abs(th).max() <= 60 and np.abs(om).max() <= 300
    assert np.abs(th).max() > 50 and np.abs(om).max() > 250  # uniform over the whole range


def test_observation_is_cos_sin_omega():
    env = vip.envs.BalanceEnv()
    obs, _ = env.reset(seed=3)
    assert obs == pytest.approx([math.cos(env.theta_rad), math.sin(env.theta_rad), env.omega_rad_s], rel=1e-6)


def test_reward_eq1_by_hand():
    env = vip.envs.BalanceEnv()
    assert env.reward(math.radians(29.9), 4.0, 1.0) == 0.0            # inside ±30°: no cost
    assert env.reward(math.radians(-29.9), -4.0, -1.0) == 0.0
    th = math.radians(40.0)                                          # 0.69813 rad
    assert env.reward(th, 2.0, 0.5) == pytest.approx(-(0.48738787 + 0.4 + 0.0025), rel=1e-7)
    assert env.reward(-th, -2.0, -0.5) == pytest.approx(-0.88988787, rel=1e-7)


def test_step_reward_uses_the_state_before_the_step():
    env = vip.envs.BalanceEnv()
    env.reset(seed=0)
    env.theta_rad, env.omega_rad_s = math.radians(45.0), -1.0
    _, r, *_ = env.step(np.array([0.5], np.float32))
    assert r == pytest.approx(-(math.radians(45.0) ** 2 + 0.1 * 1.0 + 0.01 * 0.25))


def test_one_step_is_four_engine_physics_steps():
    env = vip.envs.BalanceEnv()
    env.reset(seed=0)
    env.theta_rad, env.omega_rad_s = 0.2, -0.5
    obs, *_ = env.step(np.array([0.5], np.float32))  # exact in float32
    p = physics.PhysicsParams()
    th, om = np.float64(0.2), np.float64(-0.5)
    for _ in range(4):
        th, om, _ = physics.step(p, th, om, np.float64(0.5))
    assert env.theta_rad == th and env.omega_rad_s == om
    assert obs == pytest.approx(np.array([math.cos(th), math.sin(th), om], np.float32))


def test_termination_beyond_60_deg_and_truncation_by_step_count():
    env = vip.envs.BalanceEnv()
    env.reset(seed=0)
    env.theta_rad, env.omega_rad_s = math.radians(59.0), 3.0
    _, _, term, trunc, info = env.step(np.array([1.0], np.float32))
    assert term and not trunc and info["crashed"]
    env = vip.envs.BalanceEnv(max_episode_steps=3, reset_theta_deg=0.0, reset_omega_deg_s=0.0)
    env.reset(seed=0)
    flags = [env.step(np.array([0.0], np.float32))[2:4] for _ in range(3)]
    assert flags == [(False, False), (False, False), (False, True)]


def test_physics_preset_by_name():
    assert vip.envs.BalanceEnv(physics_preset="pyvip").params == physics.PhysicsParams()
    mars = vip.envs.BalanceEnv(physics_preset="mars").params
    assert mars.k_gravity_rad_s2 > physics.PhysicsParams().k_gravity_rad_s2
