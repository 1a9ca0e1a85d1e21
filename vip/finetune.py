"""Fine-tune an assistant on the study's coaching disagreements (paper §5.2):

    python -m vip.finetune assistant=A data=outputs/human_ai [+study=...] [target=human]

Input: every finished session-1 coaching trial in `data` whose assistant is `assistant` (a key of
`study.assistants`), i.e. all people who coached that model. Each sample is the model's own input
window (engine format (W, 4) [θ, ω, d, destab] at the model's rate), the model's action and the
person's (opposite-direction) input. The training target is, by default, the model's action with
the person's direction, −model_action (REF's study notebook, for every model kind);
`target=human` uses the person's raw input instead (REF's interactive tool, DL models).

By kind (`study.assistants.<key>.kind`):
* rl (SAC, DDPG, SAC-BC, DDPG-BC): behaviour cloning of the SB3 actor on (obs [cos θ, sin θ, ω]
  of the newest window row → target), MSE, the optimiser and budget of `bc` in conf/finetune.yaml;
  rebuilt trainable from its stored state dicts and re-registered through `vip.registry`.
* sac_airl: further AIRL rounds (imitation) with the loaded SAC as generator and a fresh shaped
  reward net; demonstrations are the samples with next states from one env step with the target
  action (REF). `airl` in conf/finetune.yaml.
* dl: ordinary supervised fine-tuning of the registered torch regressor (Huber loss on its own
  normalised targets, Adam); runs it in the engine through `vip.policies.dl`.
* pd: the analytic PD assistant's gains, refit by ridge regression of the targets on −[θ, ω]
  shrunk toward the original gains (`pd.ridge`), so a handful of disagreements cannot flip it.

Every kind registers a new version of the assistant's registered model with alias `hitl` (PD
assistants get a registered model `vip-pd-<label>`, gains in the version's tags, so that
`registered_pd` rebuilds it), and logs to one MLflow run: the number of samples and people, the
fit's loss before/after, and the solo performance (crashes, mean |θ|) of the original and of the
fine-tuned assistant flying alone in the engine (`evaluate`).
"""
from __future__ import annotations

import copy
import math
import sys
import tempfile
import time
from pathlib import Path
from typing import Mapping

import numpy as np

from vip.config import ConfigError, to_container
from vip.sim.policy import OMEGA, THETA
from vip.study_models import (ALIAS, ORIGINAL_ALIAS, finetuned_policy_config,  # noqa: F401
                               original_policy_config, registered_name)

KINDS = ("pd", "rl", "sac_airl", "dl")
CONF_DIR = str(Path(__file__).resolve().parent.parent / "conf")


# ---------------------------------------------------------------------------------------------
# Names and configs

def pin_original(entry: Mapping) -> None:
    """Before registering a `hitl` version: give the version a bare name refers to now alias `original`."""
    uri = entry["policy"].get("model")
    if not uri:
        return
    from mlflow.tracking import MlflowClient

    from vip.registry import parse, resolve

    name, alias, version = parse(str(uri))
    if alias is None and version is None:
        mv = resolve(str(uri))
        MlflowClient().set_registered_model_alias(name, ORIGINAL_ALIAS, str(mv.version))


def finetune_command(key: str, study: str | None = None) -> str:
    return f"python -m vip.finetune assistant={key} data=<coaching runs dir>" + (f" study={study}" if study else "")


def registered_pd(model: str, name: str = "pd_hitl", sample_rate_hz: float = 50.0):
    """Builder: a PD assistant whose gains are the tags of a registered `vip-pd-*` version."""
    from mlflow.tracking import MlflowClient

    from vip.policies.analytic import PDAssistant
    from vip.registry import resolve

    mv = resolve(model, "python -m vip.finetune assistant=<key> data=<coaching runs dir>")
    tags = MlflowClient().get_model_version(mv.name, mv.version).tags
    return PDAssistant(kp=float(tags["kp"]), kd=float(tags["kd"]), sample_rate_hz=sample_rate_hz, name=name)


# ---------------------------------------------------------------------------------------------
# Data

def coaching_data(data_dir, key: str) -> dict:
    """All finished coaching trials of assistant `key` under `data_dir` (any participant)."""
    from vip.play import store

    windows, model, human, who = [], [], [], []
    trials = 0
    for meta_path in sorted(Path(data_dir).rglob("trial_*.json")):
        meta = store.read_json(meta_path)
        if meta.get("mode") != "coaching" or meta.get("assistant_key") != key:
            continue
        if meta.get("assistant_version", "original") != "original":
            continue
        trials += 1
        npz = meta_path.with_name(meta_path.stem + "_disagreements.npz")
        if not npz.exists():
            continue
        z = np.load(npz)
        if len(z["model_action"]):
            windows.append(z["window"])
            model.append(z["model_action"])
            human.append(z["human_action"])
            who += [meta.get("participant")] * len(z["model_action"])
    if trials == 0:
        raise ValueError(f"no coaching trials of assistant {key!r} under {data_dir}: run session 1 first "
                         f"(python -m vip.play +study=... session=1 participant=...)")
    if not model:
        return {"window": np.zeros((0, 1, 4)), "model_action": np.zeros(0), "human_action": np.zeros(0),
                "participant": np.array([], dtype=object), "trials": trials}
    shapes = {w.shape[1:] for w in windows}
    if len(shapes) != 1:
        raise ValueError(f"coaching windows of assistant {key!r} differ in shape: {sorted(shapes)}")
    return {"window": np.concatenate(windows), "model_action": np.concatenate(model),
            "human_action": np.concatenate(human), "participant": np.array(who, dtype=object), "trials": trials}


def targets(data: Mapping, rule: str = "model_flipped") -> np.ndarray:
    """model_flipped: −model_action (the person's direction, the model's magnitude); human: the input."""
    if rule == "model_flipped":
        return np.clip(-np.asarray(data["model_action"], float), -1.0, 1.0)
    if rule == "human":
        return np.clip(np.asarray(data["human_action"], float), -1.0, 1.0)
    raise ConfigError(f"target={rule!r} is invalid: expected model_flipped or human")


# ---------------------------------------------------------------------------------------------
# Fine-tuning by kind. Each returns (assistant policy after, figures, register callable).

def _fit_pd(entry, data, t, cfg):
    from vip.policies.analytic import PDAssistant

    pol = entry["policy"]
    g0 = np.array([float(pol.get("kp", 0.3)), float(pol.get("kd", 0.12))])
    X = data["window"][:, -1, [THETA, OMEGA]]
    lam = float(cfg["pd"]["ridge"]) * max(len(t), 1)
    A = X.T @ X + lam * np.eye(2)
    g = np.linalg.solve(A, -X.T @ t + lam * g0) if len(t) else g0
    mse = lambda gg: float(np.mean((np.clip(-(X @ gg), -1, 1) - t) ** 2)) if len(t) else float("nan")  # noqa: E731
    after = PDAssistant(kp=float(g[0]), kd=float(g[1]), sample_rate_hz=float(pol.get("sample_rate_hz", 50.0)),
                        name=f"{pol.get('name', 'pd')}_{ALIAS}")
    figures = {"loss_before": mse(g0), "loss_after": mse(g), "kp_before": g0[0], "kd_before": g0[1],
               "kp_after": float(g[0]), "kd_after": float(g[1])}

    def register(name):
        return _register_pd(name, float(g[0]), float(g[1]))

    return after, figures, register


def _register_pd(name: str, kp: float, kd: float):
    from mlflow.tracking import MlflowClient

    from vip import registry

    mv = registry.log_pd(name, kp, kd)
    client = MlflowClient()
    client.set_model_version_tag(name, str(mv.version), "kp", repr(kp))
    client.set_model_version_tag(name, str(mv.version), "kd", repr(kd))
    return client.get_model_version(name, str(mv.version))


def _rl_model(entry, lr_override: float | None = None, env=None):
    """(SB3 model, its algo, its training kind) of a registered RL assistant, rebuilt trainable
    from its stored spec and state dicts (vip.models.store; nothing unpickled)."""
    from vip.models import store
    from vip.registry import model_files

    with model_files(str(entry["policy"]["model"]), "python -m vip.train model=rl/<kind>") as (_, local):
        spec_file = store.spec_file(local)
        if spec_file.name != store.SB3_SPEC:
            raise ConfigError(f"policy.model={entry['policy']['model']} is not an SB3 assistant ({spec_file.name})")
        spec_dir = spec_file.parent
        spec = store.read_sb3_spec(spec_dir)
        model = store.load_sb3_algorithm(spec_dir, env=env, learning_rate=0.0 if lr_override is None else lr_override)
    return model, spec["algo"], spec["kind"]


def _rl_obs(window: np.ndarray) -> np.ndarray:
    from vip.policies.rl import observation

    return observation(window[:, -1, THETA], window[:, -1, OMEGA])


def _fit_rl(entry, data, t, cfg):
    import torch

    from vip.policies.rl import RLAssistant, SB3Actor

    model, algo, kind = _rl_model(entry)
    bc = cfg["bc"]
    actor = model.actor
    obs = torch.as_tensor(_rl_obs(data["window"]))
    tgt = torch.as_tensor(t, dtype=torch.float32).reshape(-1, 1)

    def forward(x):
        return actor(x, deterministic=True) if algo == "sac" else actor(x)

    def loss_now():
        with torch.no_grad():
            return float(torch.nn.functional.mse_loss(forward(obs), tgt)) if len(t) else float("nan")

    before = loss_now()
    opt = getattr(torch.optim, bc["optimizer"])(actor.parameters(), lr=float(bc["learning_rate"]))
    rng = np.random.default_rng(int(cfg.get("seed", 0)))
    torch.manual_seed(int(cfg.get("seed", 0)))
    for _ in range(int(bc["epochs"]) if len(t) else 0):
        actor.train()
        perm = rng.permutation(len(t))
        for i in range(0, len(perm), int(bc["batch_size"])):
            idx = torch.as_tensor(perm[i:i + int(bc["batch_size"])])
            loss = torch.nn.functional.mse_loss(forward(obs[idx]), tgt[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
    actor.set_training_mode(False)
    if hasattr(model, "actor_target"):
        model.actor_target.load_state_dict(actor.state_dict())
    after = RLAssistant(SB3Actor(model.policy), name=f"{entry['policy'].get('name', 'rl')}_{ALIAS}")
    figures = {"loss_before": before, "loss_after": loss_now()}
    return after, figures, lambda name: _register_rl(model, name, kind)


def _register_rl(model, name: str, kind: str):
    from vip.registry import log_sb3

    return log_sb3(model, {"algo": kind, "registered_name": name}, ALIAS)


def _fit_airl(entry, data, t, cfg):
    from imitation.algorithms.adversarial.airl import AIRL
    from imitation.data.types import Transitions
    from imitation.rewards.reward_nets import BasicShapedRewardNet
    from imitation.util import logger as imit_logger
    from imitation.util.networks import RunningNorm
    from stable_baselines3.common.env_util import make_vec_env

    from vip.envs import BalanceEnv
    from vip.policies.rl import RLAssistant, SB3Actor

    a = cfg["airl"]
    env_kwargs = dict(a.get("env") or {})
    venv = make_vec_env(BalanceEnv, n_envs=int(a["n_envs"]), seed=int(cfg.get("seed", 0)),
                        env_kwargs={"physics_preset": cfg.get("physics"), **env_kwargs})
    model, algo, kind = _rl_model(entry, lr_override=float(a["learning_rate"]), env=venv)
    env = BalanceEnv(cfg.get("physics"), **env_kwargs)
    obs = _rl_obs(data["window"])
    nxt, dones = [], []
    for w, act in zip(data["window"], t):
        env.theta_rad, env.omega_rad_s, env.steps = float(w[-1, THETA]), float(w[-1, OMEGA]), 0
        o, _, crashed, _, _ = env.step(np.array([act], np.float32))
        nxt.append(o)
        dones.append(crashed)
    demos = Transitions(obs=obs, acts=np.asarray(t, np.float32).reshape(-1, 1), infos=np.array([{}] * len(t)),
                        next_obs=np.asarray(nxt, np.float32), dones=np.asarray(dones, bool))
    reward_net = BasicShapedRewardNet(venv.observation_space, venv.action_space, normalize_input_layer=RunningNorm)
    with tempfile.TemporaryDirectory() as tmp:
        trainer = AIRL(demonstrations=demos, demo_batch_size=min(int(a["demo_batch_size"]), len(t)), venv=venv,
                       gen_algo=model, reward_net=reward_net, n_disc_updates_per_round=int(a["n_disc_updates_per_round"]),
                       gen_train_timesteps=int(a["gen_train_timesteps"]),
                       gen_replay_buffer_capacity=int(a["gen_replay_buffer_capacity"]), allow_variable_horizon=True,
                       log_dir=tmp, custom_logger=imit_logger.configure(folder=tmp, format_strs=[]))
        if len(t):
            trainer.train(total_timesteps=int(a["timesteps"]))
    after = RLAssistant(SB3Actor(model.policy), name=f"{entry['policy'].get('name', 'sac_airl')}_{ALIAS}")
    return after, {"demo_transitions": float(len(t))}, lambda name: _register_rl(model, name, kind)


def _dl_adapter():
    try:
        from vip.policies import dl
    except ImportError:
        raise ConfigError("fine-tuning DL assistants needs the DL policy adapter vip.policies.dl "
                          "(not available yet): it runs a registered DeflectionRegressor in the engine") from None
    return dl


def _fit_dl(entry, data, t, cfg):
    import torch

    from vip import registry

    dl = _dl_adapter()
    uri = str(entry["policy"]["model"])
    module = copy.deepcopy(registry.load_torch(uri))
    x = torch.as_tensor(data["window"][:, -module.n_steps:, :3], dtype=torch.float32)
    if x.shape[1] != module.n_steps:
        raise ValueError(f"coaching windows have {x.shape[1]} samples, the model needs {module.n_steps}")
    y = torch.as_tensor(t, dtype=torch.float32)
    f = cfg["dl"]

    def loss_now():
        module.eval()
        with torch.no_grad():
            return float(module.loss(x, y)) if len(t) else float("nan")

    before = loss_now()
    opt = torch.optim.Adam(module.parameters(), lr=float(f["learning_rate"]))
    rng = np.random.default_rng(int(cfg.get("seed", 0)))
    torch.manual_seed(int(cfg.get("seed", 0)))
    for _ in range(int(f["epochs"]) if len(t) else 0):
        module.train()
        perm = rng.permutation(len(t))
        for i in range(0, len(perm), int(f["batch_size"])):
            idx = torch.as_tensor(perm[i:i + int(f["batch_size"])])
            loss = module.loss(x[idx], y[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
    module.eval()
    after = dl.DLPolicy(module, name=f"{entry['policy'].get('name', 'dl')}_{ALIAS}")
    return after, {"loss_before": before, "loss_after": loss_now()}, lambda name: _register_dl(module, name)


def _register_dl(module, name: str):
    from vip import registry

    return registry.log_torch(module, name)


FITS = {"pd": _fit_pd, "rl": _fit_rl, "sac_airl": _fit_airl, "dl": _fit_dl}


# ---------------------------------------------------------------------------------------------
# Evaluation and the entry point

def fly_solo(policy, physics, evaluate: Mapping) -> dict[str, float]:
    """The assistant flying alone in the engine: crashes (summed) and mean |θ| (deg)."""
    from vip import metrics
    from vip.sim.engine import TrialParams, simulate

    trial = TrialParams(n_trials=int(evaluate["n_trials"]), duration_s=float(evaluate["duration_s"]),
                        seed=int(evaluate["seed"]))
    agg = metrics.aggregate(metrics.per_trial(simulate(physics, trial, policy).to_frame()))
    return {"crashes": float(agg["crashes"]), "mean_abs_theta_deg": float(agg["mean_abs_theta_deg"]),
            "pct_destab": float(agg["pct_destab"])}


def finetune(cfg: Mapping) -> dict:
    """Fine-tune study assistant `assistant_key` on the coaching data under `data_dir`; register it."""
    import mlflow
    import torch

    from vip import tracking
    from vip.config import build_policy, physics_params

    torch.set_num_threads(1)
    study = cfg["study"]
    key = str(cfg["assistant_key"])
    if key not in study["assistants"]:
        raise ConfigError(f"assistant={key!r} is not in study.assistants: expected one of {', '.join(study['assistants'])}")
    entry = study["assistants"][key]
    kind = entry.get("kind")
    if kind not in KINDS:
        raise ConfigError(f"study.assistants.{key}.kind={kind!r} is invalid: expected one of {', '.join(KINDS)}")
    t0 = time.perf_counter()
    data = coaching_data(cfg["data_dir"], key)
    t = targets(data, str(cfg.get("target", "model_flipped")))
    physics = physics_params(cfg["physics"])
    exp_id = tracking.prepare_store(cfg["tracking"])
    name = registered_name(entry)
    before_policy = build_policy(original_policy_config(entry), "assistant")
    mlflow.end_run()
    with mlflow.start_run(experiment_id=exp_id, run_name=f"finetune {key} ({entry.get('label', key)})",
                          tags={"vip.kind": "finetune", "vip.study": str(study.get("name")), "vip.assistant": key,
                                "vip.assistant_kind": kind, "vip.registered_name": name,
                                "vip.git_commit": tracking.git_commit()}):
        people = sorted(set(data["participant"].tolist()))
        mlflow.log_params({"assistant": key, "label": entry.get("label", key), "kind": kind,
                           "data_dir": str(cfg["data_dir"]), "target": cfg.get("target", "model_flipped"),
                           "participants": ",".join(people)[:6000]})
        after_policy, figures, register = FITS[kind](entry, data, t, cfg)
        solo_before = fly_solo(before_policy, physics, cfg["evaluate"])
        solo_after = fly_solo(after_policy, physics, cfg["evaluate"])
        pin_original(entry)
        mv = register(name)
        from mlflow.tracking import MlflowClient

        client = MlflowClient()
        client.set_registered_model_alias(name, ALIAS, str(mv.version))
        client.set_model_version_tag(name, str(mv.version), "finetuned_from", str(entry["policy"].get("model", "pd")))
        client.set_model_version_tag(name, str(mv.version), "hitl_samples", str(len(t)))
        out = {"samples": float(len(t)), "people": float(len(people)), "trials": float(data["trials"]),
               **{k: float(v) for k, v in figures.items()},
               **{f"solo_before_{k}": v for k, v in solo_before.items()},
               **{f"solo_after_{k}": v for k, v in solo_after.items()},
               "time_s": time.perf_counter() - t0}
        mlflow.log_metrics({k: v for k, v in out.items() if math.isfinite(v)})
    out.update({"registered_name": name, "version": str(mv.version), "alias": ALIAS, "kind": kind})
    print(f"[vip.finetune] {key} ({kind}): {len(t)} samples from {len(people)} people -> {name} v{mv.version} "
          f"@{ALIAS}; solo crashes {solo_before['crashes']:.0f} -> {solo_after['crashes']:.0f}")
    return out


def compose_config(overrides: list[str]) -> dict:
    """conf/finetune.yaml with overrides; `assistant=` / `data=` are this command's own keys."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    rewritten = []
    for o in overrides:
        if o.startswith("assistant="):
            o = "assistant_key=" + o.split("=", 1)[1]
        elif o.startswith("data="):
            o = "data_dir=" + o.split("=", 1)[1]
        elif o.startswith("+study="):
            o = "study=" + o.split("=", 1)[1]
        rewritten.append(o)
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
            return to_container(compose(config_name="finetune", overrides=rewritten))
    finally:
        GlobalHydra.instance().clear()


def main(argv: list[str] | None = None) -> dict | None:
    argv = sys.argv[1:] if argv is None else argv
    from vip.cli import HELP_FLAGS, app_help
    from vip.registry import ModelNotRegistered, RegistryUnavailable
    from vip.tracking import StoreUnreachable

    if any(a in HELP_FLAGS for a in argv):
        print(app_help(__doc__, CONF_DIR, "finetune"))
        return None

    try:
        return finetune(compose_config(argv))
    except (ConfigError, ValueError, ModelNotRegistered, RegistryUnavailable, StoreUnreachable) as e:
        print(f"vip.finetune: error: {e}", file=sys.stderr)
        raise SystemExit(2)


if __name__ == "__main__":
    main()
