"""Train the RL and imitation assistants and register them: SAC, DDPG, SAC-BC, DDPG-BC, SAC-AIRL.

`python -m vip.train model=rl/<kind> [profile=quick|paper]` calls `train(cfg)` inside an active
MLflow run. Every number comes from the model's YAML (`conf/model/rl/<kind>.yaml`, in
rl-baselines3-zoo style: `hyperparams` go straight to the SB3 constructor, `budget.<profile>`
sets the training length); none is written here.

* sac, ddpg: SB3 on `vip/Balance-v0` with NormalActionNoise(0, σ) (REF: σ = 0.1, 10 000 steps).
* sac_bc, ddpg_bc: behaviour cloning of a fresh SB3 actor on the Good experts' balancing rows
  (obs [cos θ, sin θ, ω] → d in the VIP sign), saved as a normal SB3 model. This is an explicit
  loop, not `imitation.algorithms.bc.BC`: imitation's BC needs an `ActorCriticPolicy` (its loss
  is the negative log-likelihood from `policy.evaluate_actions`), which SB3's off-policy actors
  do not have (DDPG's actor is deterministic, SAC's policy has no `evaluate_actions`). As in REF
  the loss is the MSE between the actor's action and the expert's (Adadelta, StepLR per epoch,
  random train/test split); we regress the deterministic action, the one the assistant uses
  (REF regressed SAC's reparameterised sample, `bc.stochastic: true` does that).
* sac_airl: imitation's AIRL with a SAC generator on `n_envs` vectorised envs and a
  BasicShapedRewardNet with RunningNorm inputs; demonstrations are the experts' consecutive
  balancing rows (done where the next row leaves phase 3), as in REF. `gen_train_timesteps` is
  set explicitly (imitation's default, one vector step per round, spends most of the time in
  per-round overhead) and imitation's logger writes nowhere.

Curves (per finished training episode, true Eq.-1 reward also for AIRL): `train/episode_reward`,
`train/episode_length`, `train/crash_rate` (rolling over `curves.rolling_episodes`), x = env steps.
After training the deterministic policy flies solo in the engine (`evaluate`: 10 × 30 s by
default) and the run gets `solo_crashes` and `solo_mean_abs_theta_deg`, checked against
`evaluate.max_crashes` / `evaluate.max_mean_abs_theta_deg`: one log line, the tag `vip.solo_check`
(pass | fail) on the run and on the registered version, the metric `solo_check_pass`; a failed
check is reported, never fatal, so a sweep goes on. The model is registered as
`<registered_name>` by `vip.registry.log_sb3` (spec + state dicts, no pickle), with the alias
`<profile>` on the new version.
"""
from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path
from typing import Any, Mapping

import numpy as np

import vip.envs  # noqa: F401  (registers vip/Balance-v0 with gymnasium)
from vip import registry, solo_flights
from vip.config import ConfigError, physics_from, to_container
from vip.data import loaders
from vip.mlflow_names import Tag
from vip.models.threads import one_torch_thread
from vip.policies.rl import RLAssistant, SB3Actor, observation, sb3_class

ALGOS = {  # kind → SB3 algorithm that holds the result
    "sac": "sac", "ddpg": "ddpg", "sac_bc": "sac", "ddpg_bc": "ddpg", "sac_airl": "sac",
}
BUDGET_KEYS = {"sac": ("timesteps",), "ddpg": ("timesteps",), "sac_bc": ("epochs",),
               "ddpg_bc": ("epochs",), "sac_airl": ("timesteps",)}
SOLO_CHECK_VALUES = {True: "pass", False: "fail"}
GENERATE_DATA = "python -m vip.data.generate size=quick"


# ---------------------------------------------------------------------------------------------
# Configuration

def _model(cfg) -> dict:
    """The resolved run config as plain data, without the `hydra` node."""
    return to_container(cfg)


def validate(cfg) -> None:
    """One-line ConfigError for the first problem in the model section (before anything runs)."""
    c = _model(cfg)
    m, profile = c["model"], c.get("profile")
    kind = m.get("algo")
    if kind not in ALGOS:
        raise ConfigError(f"model.algo={kind!r} is invalid: expected one of {', '.join(ALGOS)}")
    for key in ("registered_name", "env", "hyperparams", "budget", "evaluate", "curves"):
        if key not in m:
            raise ConfigError(f"model.{key} is missing: expected it in conf/model/rl/{m.get('name')}.yaml")
    budget = m["budget"].get(profile) if isinstance(m["budget"], Mapping) else None
    if not isinstance(budget, Mapping):
        raise ConfigError(f"model.budget.{profile} is missing: expected a budget per profile (quick, paper)")
    for key in BUDGET_KEYS[kind]:
        v = budget.get(key)
        if not isinstance(v, int) or isinstance(v, bool) or v < 1:
            raise ConfigError(f"model.budget.{profile}.{key}={v!r} is invalid: expected a whole number ≥ 1")
    ev = m["evaluate"]
    for key in ("max_crashes", "max_mean_abs_theta_deg"):
        v = ev.get(key) if isinstance(ev, Mapping) else None
        if not isinstance(v, (int, float)) or isinstance(v, bool) or v < 0:
            raise ConfigError(f"model.evaluate.{key}={v!r} is invalid: expected a number ≥ 0 "
                              "(the solo check's threshold)")
    sigma = m.get("action_noise_sigma")
    if not isinstance(sigma, (int, float)) or sigma < 0:
        raise ConfigError(f"model.action_noise_sigma={sigma!r} is invalid: expected a number ≥ 0")
    if kind in ("sac_bc", "ddpg_bc", "sac_airl"):
        mars = (c.get("data") or {}).get("mars") or {}
        for key in ("path", "proficiency_path"):
            p = mars.get(key)
            if not p or not Path(str(p)).exists():
                raise ConfigError(f"data.mars.{key}={p!r} is invalid: file not found "
                                  f"(the expert data; create it with: {GENERATE_DATA})")


def _budget(m: Mapping, profile: str) -> dict:
    return dict(m["budget"][profile])


def _hyperparams(m: Mapping) -> dict:
    """The YAML block as SB3 constructor kwargs (YAML lists → the tuples SB3 expects)."""
    hp = dict(m["hyperparams"])
    if isinstance(hp.get("train_freq"), list):
        hp["train_freq"] = tuple(hp["train_freq"])
    return hp


# ---------------------------------------------------------------------------------------------
# Environments and curves

class EpisodeCurves:
    """Finished training episodes of every env copy, logged to MLflow in batches.

    A gymnasium wrapper (`wrap`) records each episode's true reward, length and crash below any
    reward relabelling (AIRL), so the curves of all five algorithms mean the same thing."""

    def __init__(self, rolling_episodes: int, flush_every_episodes: int):
        self.rolling = int(rolling_episodes)
        self.flush_every = int(flush_every_episodes)
        self.env_steps = 0
        self.episodes: list[tuple[int, float, int, bool]] = []
        self._logged = 0

    def wrap(self, env):
        import gymnasium as gym

        curves = self

        class _Record(gym.Wrapper):
            def reset(self, **kwargs):
                self._ret, self._len, self._crashed = 0.0, 0, False
                return self.env.reset(**kwargs)

            def step(self, action):
                obs, r, term, trunc, info = self.env.step(action)
                curves.env_steps += 1
                self._ret += float(r)
                self._len += 1
                self._crashed |= bool(info.get("crashed", term))  # an env may restart after a crash
                if term or trunc:
                    curves.episodes.append((curves.env_steps, self._ret, self._len, self._crashed))
                return obs, r, term, trunc, info

        return _Record(env)

    def flush(self, force: bool = False) -> None:
        import mlflow
        from mlflow.entities import Metric

        if self._logged == len(self.episodes) or (not force and len(self.episodes) - self._logged < self.flush_every):
            return
        now = int(time.time() * 1000)
        crashed = np.array([e[3] for e in self.episodes], dtype=float)
        ms = []
        for i in range(self._logged, len(self.episodes)):
            step, ret, length, _ = self.episodes[i]
            rate = float(crashed[max(0, i + 1 - self.rolling): i + 1].mean())
            ms += [Metric("train/episode_reward", ret, now, step), Metric("train/episode_length", float(length), now, step),
                   Metric("train/crash_rate", rate, now, step)]
        run_id = mlflow.active_run().info.run_id
        client = mlflow.tracking.MlflowClient()
        for i in range(0, len(ms), 900):
            client.log_batch(run_id, metrics=ms[i:i + 900])
        self._logged = len(self.episodes)

    def summary(self) -> dict[str, float]:
        if not self.episodes:
            return {"train_episodes": 0.0}
        tail = self.episodes[-self.rolling:]
        return {"train_episodes": float(len(self.episodes)),
                "train_final_episode_reward": float(np.mean([e[1] for e in tail])),
                "train_final_crash_rate": float(np.mean([e[3] for e in tail]))}


def make_env(m: Mapping, physics: Mapping | None):
    """One unwrapped `vip/Balance-v0` with the model's env settings and the run's physics."""
    import gymnasium as gym

    kwargs = dict(m["env"].get("kwargs") or {})
    kwargs["physics_preset"] = physics
    return gym.make(m["env"]["id"], **kwargs).unwrapped


def make_venv(m: Mapping, physics: Mapping | None, curves: EpisodeCurves, seed: int, n_envs: int | None = None):
    """A DummyVecEnv of `vip/Balance-v0` copies with the model's env settings and the run's physics."""
    import gymnasium as gym
    from stable_baselines3.common.env_util import make_vec_env

    env = m["env"]
    kwargs = dict(env.get("kwargs") or {})
    kwargs["physics_preset"] = physics

    def factory():
        return curves.wrap(gym.make(env["id"], **kwargs))

    return make_vec_env(factory, n_envs=int(n_envs or env["n_envs"]), seed=seed)


def flush_callback(curves: EpisodeCurves):
    """An SB3 callback that flushes the curves every few episodes while `learn` runs."""
    from stable_baselines3.common.callbacks import BaseCallback

    class _Flush(BaseCallback):
        def _on_step(self) -> bool:
            curves.flush()
            return True

    return _Flush()


def _new_model(m: Mapping, venv, seed: int):
    from stable_baselines3.common.noise import NormalActionNoise

    n_act = venv.action_space.shape[0]
    sigma = float(m["action_noise_sigma"])
    noise = NormalActionNoise(mean=np.zeros(n_act), sigma=sigma * np.ones(n_act)) if sigma > 0 else None
    hp = _hyperparams(m)
    policy = hp.pop("policy")
    model = sb3_class(ALGOS[m["algo"]])(policy, venv, action_noise=noise, seed=seed, device="cpu", verbose=0, **hp)
    return quiet_logger(model)


def quiet_logger(model):
    """Give an SB3 model a logger without outputs: SB3's default makes a fresh `SB3-<time>`
    folder in the temp directory on every `learn()`; the curves go to MLflow instead."""
    from stable_baselines3.common.logger import Logger

    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


# ---------------------------------------------------------------------------------------------
# Expert data (Good people's balancing phases of the MARS-format file)

def expert_rows(data_cfg: Mapping, experts: Mapping):
    """The experts' rows sorted by trial and time: a tidy frame (see vip.data.loaders)."""
    mars = data_cfg["mars"]
    frame = loaders.load(mars["path"], proficiency_path=mars["proficiency_path"])
    frame = frame[frame["proficiency"] == experts["proficiency"]]
    if frame.empty:
        raise ValueError(f"no {experts['proficiency']} people in {mars['path']}")
    return frame.sort_values(["trial_key", "t_s"], kind="stable").reset_index(drop=True)


def _obs(frame) -> np.ndarray:
    return observation(frame["theta_rad"].to_numpy(float), frame["omega_rad_s"].to_numpy(float))


def bc_dataset(frame, phase: int) -> tuple[np.ndarray, np.ndarray]:
    """(obs (N, 3), act (N, 1)) of the balancing rows."""
    sel = frame[frame["phase"] == phase]
    return _obs(sel), np.clip(sel["d"].to_numpy(np.float32), -1.0, 1.0)[:, None]


def airl_transitions(frame, phase: int, env=None):
    """imitation Transitions: consecutive row pairs of a trial whose first row is in `phase`;
    done where the next row is not (REF's construction).

    With `env` (a vip.envs.BalanceEnv), the next state and done are instead what the env's
    dynamics make of the expert's state and action (REF's construction for fine-tuning): the
    experts may have flown other physics (the MARS device) than the learner, and a discriminator
    that sees both would tell them apart by the dynamics rather than by the behaviour."""
    from imitation.data.types import Transitions

    keys = frame["trial_key"].astype(str).to_numpy()
    ph = frame["phase"].to_numpy()
    same = keys[1:] == keys[:-1]
    cur = np.flatnonzero(same & (ph[:-1] == phase))
    obs = _obs(frame)
    acts = np.clip(frame["d"].to_numpy(np.float32), -1.0, 1.0)[:, None]
    if env is None:
        next_obs, dones = obs[cur + 1], ph[cur + 1] != phase
    else:
        theta, omega, dones = env.advance(frame["theta_rad"].to_numpy(float)[cur],
                                          frame["omega_rad_s"].to_numpy(float)[cur], acts[cur, 0])
        next_obs = observation(theta, np.clip(omega, -env.omega_limit_rad_s, env.omega_limit_rad_s))
    return Transitions(obs=obs[cur], acts=acts[cur], infos=np.array([{}] * len(cur)),
                       next_obs=next_obs, dones=dones)


# ---------------------------------------------------------------------------------------------
# The three training recipes

def _train_rl(m, c, curves, seed):
    venv = make_venv(m, c.get("physics"), curves, seed)
    model = _new_model(m, venv, seed)
    steps = _budget(m, c["profile"])["timesteps"]
    model.learn(total_timesteps=steps, callback=flush_callback(curves))
    return model, {"timesteps": float(model.num_timesteps)}


def _train_bc(m, c, curves, seed):
    import torch

    b, bc = _budget(m, c["profile"]), m["bc"]
    t0 = time.perf_counter()
    obs, act = bc_dataset(expert_rows(c["data"], m["experts"]), int(m["experts"]["phase"]))
    load_minutes = (time.perf_counter() - t0) / 60.0
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(obs))
    if b.get("max_transitions"):
        order = order[: int(b["max_transitions"])]
    n_test = int(round(len(order) * float(bc["test_fraction"])))
    test, tr = order[:n_test], order[n_test:]
    venv = make_venv(m, c.get("physics"), curves, seed)
    model = _new_model(m, venv, seed)
    actor = model.actor
    torch.manual_seed(seed)
    opt = getattr(torch.optim, bc["optimizer"])(actor.parameters(), lr=float(bc["learning_rate"]))
    sched = torch.optim.lr_scheduler.StepLR(opt, step_size=1, gamma=float(bc["lr_gamma_per_epoch"]))
    obs_t, act_t = torch.as_tensor(obs), torch.as_tensor(act)
    stochastic = bool(bc["stochastic"]) and ALGOS[m["algo"]] == "sac"

    def forward(x):
        return actor(x, deterministic=not stochastic) if ALGOS[m["algo"]] == "sac" else actor(x)

    import mlflow

    batch, test_batch = int(bc["batch_size"]), int(bc["test_batch_size"])
    test_mse = float("nan")
    updates = 0
    for epoch in range(int(b["epochs"])):
        actor.train()
        perm = tr[rng.permutation(len(tr))]
        losses = []
        for i in range(0, len(perm), batch):
            idx = torch.as_tensor(perm[i:i + batch])
            loss = torch.nn.functional.mse_loss(forward(obs_t[idx]), act_t[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
            losses.append(loss.item())
            updates += 1
        sched.step()
        actor.eval()
        with torch.no_grad():
            se = sum(float(((actor(obs_t[torch.as_tensor(test[i:i + test_batch])], deterministic=True)
                              if ALGOS[m["algo"]] == "sac" else actor(obs_t[torch.as_tensor(test[i:i + test_batch])]))
                             - act_t[torch.as_tensor(test[i:i + test_batch])]).pow(2).sum())
                     for i in range(0, len(test), test_batch))
        test_mse = se / max(len(test), 1)
        mlflow.log_metrics({"bc/train_mse": float(np.mean(losses)) if losses else float("nan"),
                            "bc/test_mse": test_mse}, step=epoch)
    if hasattr(model, "actor_target"):  # DDPG: the target starts where the clone ended
        model.actor_target.load_state_dict(actor.state_dict())
    actor.set_training_mode(False)
    return model, {"epochs": float(b["epochs"]), "bc_transitions": float(len(tr)), "bc_updates": float(updates),
                   "bc_test_mse": test_mse, "timesteps": 0.0, "expert_load_minutes": load_minutes}


def _train_airl(m, c, curves, seed):
    from imitation.algorithms.adversarial.airl import AIRL
    from imitation.rewards.reward_nets import BasicShapedRewardNet
    from imitation.util import logger as imit_logger
    from imitation.util.networks import RunningNorm

    a = m["airl"]
    t0 = time.perf_counter()
    replay = m["experts"]["next_state"]
    if replay not in ("recorded", "env"):
        raise ValueError(f"model.experts.next_state={replay!r} is invalid: expected recorded or env")
    env = make_env(m, c.get("physics")) if replay == "env" else None
    demos = airl_transitions(expert_rows(c["data"], m["experts"]), int(m["experts"]["phase"]), env)
    load_minutes = (time.perf_counter() - t0) / 60.0
    venv = make_venv(m, c.get("physics"), curves, seed)
    gen = _new_model(m, venv, seed)
    net_kwargs = dict(a.get("reward_net") or {})
    norm = net_kwargs.pop("normalize_input_layer", "RunningNorm")
    if norm != "RunningNorm":
        raise ValueError(f"model.airl.reward_net.normalize_input_layer={norm!r} is invalid: expected RunningNorm")
    reward_net = BasicShapedRewardNet(venv.observation_space, venv.action_space,
                                      normalize_input_layer=RunningNorm, **net_kwargs)
    steps = _budget(m, c["profile"])["timesteps"]
    with tempfile.TemporaryDirectory() as tmp:
        trainer = AIRL(demonstrations=demos, demo_batch_size=int(a["demo_batch_size"]), venv=venv, gen_algo=gen,
                       reward_net=reward_net, n_disc_updates_per_round=int(a["n_disc_updates_per_round"]),
                       gen_train_timesteps=int(a["gen_train_timesteps"]),
                       gen_replay_buffer_capacity=int(a["gen_replay_buffer_capacity"]),
                       allow_variable_horizon=bool(a["allow_variable_horizon"]),
                       disc_opt_kwargs=a.get("disc_opt_kwargs"), log_dir=tmp,
                       custom_logger=imit_logger.configure(folder=tmp, format_strs=[]))
        keeper = BestGenerator(gen, c.get("physics"), a.get("select") or {}, int(a["gen_train_timesteps"]))

        def after_round(round_index: int) -> None:
            curves.flush()
            keeper.after_round(round_index)

        trainer.train(total_timesteps=steps, callback=after_round)
    return gen, {"timesteps": float(gen.num_timesteps), "demo_transitions": float(len(demos)),
                 "expert_load_minutes": load_minutes, **keeper.restore()}


class BestGenerator:
    """Keeps the AIRL generator that flew best in short validation solos taken every
    `select.every_timesteps` (fewest crashes, then smallest mean |θ|), because adversarial training
    does not improve the generator monotonically. The validation flights use their own seed, so the
    solo check after training is not the flight the selection was made on."""

    def __init__(self, gen, physics: Mapping | None, select: Mapping, steps_per_round: int):
        every = select.get("every_timesteps")
        if every is not None and (not isinstance(every, int) or isinstance(every, bool) or every < steps_per_round):
            raise ValueError(f"model.airl.select.every_timesteps={every!r} is invalid: expected null or a whole "
                             f"number ≥ gen_train_timesteps ({steps_per_round})")
        self.gen, self.physics, self.select = gen, physics, select
        self.rounds = None if every is None else every // steps_per_round
        self.steps_per_round = steps_per_round
        self.best: tuple[tuple[float, float], int, dict] | None = None
        self.n_checkpoints = 0

    def after_round(self, round_index: int) -> None:
        if self.rounds is None or (round_index + 1) % self.rounds:
            return
        self.checkpoint(int(self.gen.num_timesteps))

    def checkpoint(self, timesteps: int) -> None:
        import copy

        import mlflow

        flight = fly_solo(self.gen, self.physics, {k: self.select[k] for k in ("n_trials", "duration_s", "seed")})
        self.n_checkpoints += 1
        score = (flight["solo_crashes"], flight["solo_mean_abs_theta_deg"])
        if math.isfinite(score[1]) and mlflow.active_run() is not None:
            mlflow.log_metrics({"train/val_crashes": score[0], "train/val_mean_abs_theta_deg": score[1]},
                               step=timesteps)
        if self.best is None or (math.isfinite(score[1]) and score < self.best[0]):
            self.best = (score, timesteps, copy.deepcopy(self.gen.policy.state_dict()))

    def restore(self) -> dict[str, float]:
        """Load the best checkpoint's weights into the generator (the last one also competes)."""
        if self.rounds is None:
            return {}
        done = int(self.gen.num_timesteps)
        if self.best is None or self.best[1] != done:
            self.checkpoint(done)
        score, timesteps, weights = self.best
        self.gen.policy.load_state_dict(weights)
        print(f"[vip] train/sac_airl: kept the generator of {timesteps} steps (validation solo: {score[0]:g} "
              f"crashes, mean |θ| {score[1]:.1f}°; {self.n_checkpoints} checkpoints)")
        return {"selected_timesteps": float(timesteps), "selection_checkpoints": float(self.n_checkpoints)}


RECIPES = {"sac": _train_rl, "ddpg": _train_rl, "sac_bc": _train_bc, "ddpg_bc": _train_bc, "sac_airl": _train_airl}


# ---------------------------------------------------------------------------------------------
# Evaluation and registration

def fly_solo(model, physics: Mapping | None, evaluate: Mapping) -> dict[str, float]:
    """The deterministic policy as a pilot in the engine (no assistant): crashes and mean |θ|."""
    flown = solo_flights.fly(RLAssistant(SB3Actor(model.policy), name="rl"), physics_from(physics),
                             int(evaluate["n_trials"]), float(evaluate["duration_s"]), int(evaluate["seed"]))
    return {"solo_crashes": flown["crashes"], "solo_mean_abs_theta_deg": flown["mean_abs_theta_deg"]}


def solo_check(figures: Mapping, evaluate: Mapping) -> tuple[bool, str]:
    """(passed, one line) for the solo flight against `evaluate.max_crashes` and
    `evaluate.max_mean_abs_theta_deg`: a trained assistant that cannot fly alone should say so."""
    crashes, theta = figures["solo_crashes"], figures["solo_mean_abs_theta_deg"]
    max_crashes, max_theta = evaluate["max_crashes"], evaluate["max_mean_abs_theta_deg"]
    ok_crashes = crashes <= max_crashes
    ok_theta = math.isfinite(theta) and theta <= max_theta
    passed = ok_crashes and ok_theta
    line = (f"solo check {'passed' if passed else 'FAILED'}: {crashes:g} crashes {'≤' if ok_crashes else '>'} "
            f"{max_crashes:g}, mean |θ| {theta:.1f}° {'≤' if ok_theta else '>'} {max_theta:g}°")
    return passed, line


def fit(cfg):
    """Train, fly solo, log and register (inside an active MLflow run); returns (model, figures)."""
    import mlflow
    import torch

    one_torch_thread()
    c = _model(cfg)
    m, seed = c["model"], int(c["seed"])
    curves = EpisodeCurves(m["curves"]["rolling_episodes"], m["curves"]["flush_every_episodes"])
    t0 = time.perf_counter()
    model, figures = RECIPES[m["algo"]](m, c, curves, seed)
    curves.flush(force=True)
    figures["train_minutes"] = (time.perf_counter() - t0) / 60.0
    figures.update(curves.summary())
    figures.update(fly_solo(model, c.get("physics"), m["evaluate"]))
    passed, line = solo_check(figures, m["evaluate"])
    figures["solo_check_pass"] = float(passed)
    print(f"[vip] train/{m['name']}: {line}")
    verdict = SOLO_CHECK_VALUES[passed]
    mlflow.set_tags({Tag.SOLO_CHECK: verdict, f"{Tag.SOLO_CHECK}_detail": line})
    mlflow.log_metrics({k: v for k, v in figures.items() if math.isfinite(v)})
    tags, description = version_tags(m, c["profile"], seed, figures, verdict, line)
    mv = registry.log_sb3(model, m, c["profile"], tags=tags, description=description,
                          model_description=f"{LABELS[m['algo']]} assistant; trained by: python -m vip.train "
                                            f"model=rl/{m['name']}")
    figures["registered_version"] = float(mv.version)
    return model, figures


LABELS = {"sac": "SAC", "ddpg": "DDPG", "sac_bc": "SAC-BC (behaviour cloning of the Good people)",
          "ddpg_bc": "DDPG-BC (behaviour cloning of the Good people)",
          "sac_airl": "SAC-AIRL (adversarial inverse RL on the Good people's balancing)"}


def version_tags(m: Mapping, profile: str, seed: int, figures: Mapping, verdict: str,
                 line: str) -> tuple[dict[str, str], str]:
    """(tags, description) of a registered RL version, as the DL zoo's versions have them: what
    it is, its budget, seed and profile, its solo flight and the command that trains it."""
    budget = m["budget"][profile]
    command = f"python -m vip.train model=rl/{m['name']} profile={profile}"
    rate = 1.0 / float(m["env"]["kwargs"]["control_dt_s"])
    tags = {Tag.SOLO_CHECK: verdict, f"{Tag.SOLO_CHECK}_detail": line, "algo": m["algo"],
            "sb3_algo": ALGOS[m["algo"]], "sample_rate_hz": f"{rate:g}", "seed": str(seed), "profile": profile,
            **{k: str(budget[k]) for k in BUDGET_KEYS[m["algo"]]},
            "solo_crashes": f"{figures['solo_crashes']:g}",
            "solo_mean_abs_theta_deg": f"{figures['solo_mean_abs_theta_deg']:.2f}", "train_command": command}
    spent = ", ".join(f"{budget[k]} {k}" for k in BUDGET_KEYS[m["algo"]])
    description = (f"{LABELS[m['algo']]} assistant (stable-baselines3 {ALGOS[m['algo']].upper()}, {rate:g} Hz, "
                   f"deterministic action on [cos θ, sin θ, ω]), trained on {m['env'].get('id', 'vip/Balance-v0')} for {spent}. "
                   f"Alone in the engine ({m['evaluate']['n_trials']} × {m['evaluate']['duration_s']:g} s): "
                   f"{line}. Profile {profile}, seed {seed}. Train: {command}")
    return tags, description


def train(cfg) -> dict[str, float]:
    """Hydra trainer (`model.trainer`): the figures of `fit` (plain numbers, cheap to pickle)."""
    return fit(cfg)[1]
