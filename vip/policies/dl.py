"""Any registered deep-learning twin / assistant as an engine Policy.

Why an adapter and not the module itself: the engine speaks in windows of
(theta, omega, d, destab) at the policy's own rate; the networks were trained on
[theta_rad, omega_rad_s, d] per sample at their data's rate. The adapter declares the module's
training rate, window and horizon (`sample_rate_hz`, `window_s`, `future_s`, read from the
module), so the engine resamples for it (a 50-Hz MARS model acts every 4th 5-ms step and sees
samples 20 ms apart), and it selects the three columns by name — omega from the OMEGA column,
never a copy of theta (REF's [theta, theta, d] swap). The whole batch goes through one forward
call: torch eager under `torch.inference_mode`, or the runtime `use_runtime` picks
(vip.policies.inference). The output is the predicted deflection (the engine clips it).

`stochastic` (pilot configs: true): a twin whose network has a mixture head (vip.models.dl_common)
acts with one draw from its predictive distribution per update instead of the mean — people
pulse, and the mean of "start, hold or end a pulse" is a motion nobody makes. The draws come from
each trial's own generator (given in `reset`, taken in blocks of `NOISE_BLOCK` updates per trial),
so a trial's actions do not depend on the batch it runs in. For a point-head network, or with
`stochastic: false` (assistant configs), the output is the network's mean and no draw is made.
`spread` scales the components' SDs (see DeflectionRegressor.sample; default 1). A twin pilot's
config says `spread: null`: the spread on the twin card of its role version
(vip.policies.twin_card), the one `vip.select_pilots` chose with the exemplar; a version without
a valid card is a one-line `TwinCardError` naming the model and the field.

Config (`conf/pilot/*_mars.yaml`, `conf/assistant/*.yaml`):
    _target_: vip.policies.dl.dl_policy
    model: models:/vip-dl-lstm-good-w0.2-mars@${profile}   # the training profile's version; or models:/<name>/<version>
A model that is not registered fails at once (`vip.registry.ModelNotRegistered`) with the
command that trains it.
"""
from __future__ import annotations

import numpy as np

from vip.models.zoo import command_for
from vip.policies import inference
from vip.sim.policy import D, OMEGA, THETA, unique_rows, window_samples

INPUT_COLUMNS = (THETA, OMEGA, D)  # the order of vip.models.dl_common.FEATURES
NOISE_BLOCK = 256  # updates of (u, z) drawn at once per trial


class DLPolicy:
    """Stateless batch policy around a DeflectionRegressor (in eval mode); `net` evaluates it
    (its forward, or for a sampling twin its mixture draw) on float32 arrays."""

    def __init__(self, module, name: str = "dl", stochastic: bool = False, spread: float = 1.0):
        self.module = module.eval()
        self.name = name
        self.sample_rate_hz = float(module.sample_rate_hz)
        self.window_s = float(module.window_s)
        self.future_s = float(module.future_s)
        self.window_samples = window_samples(self.window_s, self.sample_rate_hz)
        if self.window_samples != int(module.n_steps):
            raise ValueError(f"{name}: module expects {module.n_steps} samples but its window is "
                             f"{self.window_samples} at {self.sample_rate_hz:g} Hz")
        self.stochastic = bool(stochastic) and getattr(module, "head", "point") == "mixture"
        self.spread = float(spread)
        if not self.spread >= 0:
            raise ValueError(f"{name}: spread={spread!r}: expected a number ≥ 0")
        self.net = self._net(None)

    def use_runtime(self, settings: inference.Inference) -> None:
        """Evaluate the network with `settings`' runtime for its architecture from now on."""
        self.net = self._net(settings)

    def _net(self, settings: inference.Inference | None):
        x = np.zeros((2, self.window_samples, len(INPUT_COLUMNS)), dtype=np.float32)
        if not self.stochastic:
            return inference.net(self.module, self.module, (x,), self.module.arch, settings)
        # lazy: dl_common imports torch, which this module leaves to whoever loads a network
        from vip.models.dl_common import MixtureDraw

        uz = np.zeros(2, dtype=np.float32)
        return inference.net(self.module, MixtureDraw(self.module, self.spread), (x, uz, uz), self.module.arch,
                             settings, variant=("sample", self.spread))

    @property
    def pure(self) -> bool:
        """A mean-suggesting network depends on its window only; a sampling twin does not."""
        return not self.stochastic

    def reset(self, n_trials: int, rngs: list[np.random.Generator]) -> None:
        self.n_trials = n_trials
        self.rngs = rngs
        if self.stochastic:
            self._noise = np.zeros((n_trials, NOISE_BLOCK, 2))
            self._pos = np.full(n_trials, NOISE_BLOCK, dtype=int)

    def _draw(self, rows: np.ndarray) -> np.ndarray:
        """(len(rows), 2): u ~ U(0, 1) and z ~ N(0, 1) of each row's next update."""
        for r in rows[self._pos[rows] >= NOISE_BLOCK]:
            g = self.rngs[r]
            self._noise[r, :, 0] = g.uniform(size=NOISE_BLOCK)
            self._noise[r, :, 1] = g.standard_normal(NOISE_BLOCK)
            self._pos[r] = 0
        out = self._noise[rows, self._pos[rows]]
        self._pos[rows] += 1
        return out

    def on_crash(self, rows: np.ndarray) -> None:
        pass

    def act(self, window: np.ndarray, rows: np.ndarray) -> np.ndarray:
        x = np.ascontiguousarray(window[:, :, INPUT_COLUMNS], dtype=np.float32)
        uz = self._draw(np.asarray(rows)).astype(np.float32) if self.stochastic else None
        key = x.reshape(len(x), -1) if uz is None else np.concatenate([x.reshape(len(x), -1), uz], axis=1)
        distinct = unique_rows(key)  # every row's draws are taken above, so each generator advances as before
        if distinct is not None:
            x = x[distinct[0]]
            uz = None if uz is None else uz[distinct[0]]
        y = self.net(x) if uz is None else self.net(x, np.ascontiguousarray(uz[:, 0]), np.ascontiguousarray(uz[:, 1]))
        y = y.astype(np.float64)
        return y if distinct is None else y[distinct[1]]


def train_command_for(model: str) -> str:
    """The command that produces `model`: a zoo name → its vip.train line; a twin role → selection."""
    # lazy: vip.registry (and the twin card, which reads it) loads mlflow (~2.5 s); vip.solo_flights'
    # worker processes import this module for DLPolicy and never touch the store
    from vip.policies.twin_card import SELECT_COMMAND
    from vip.registry import parse

    name, _, _ = parse(model)
    return command_for(name) or SELECT_COMMAND


def dl_policy(model: str, name: str = "dl", train_command: str | None = None, stochastic: bool = False,
              spread: float | None = 1.0) -> DLPolicy:
    """Config target: load `model` from the registry (cached per process) and wrap it; with
    `stochastic`, a mixture-head twin samples its actions at `spread`; null: the one on the
    model's twin card (see the module docstring)."""
    from vip.policies.twin_card import twin_card  # lazy: mlflow, as in train_command_for
    from vip.registry import load_torch  # lazy: mlflow, as in train_command_for

    hint = train_command or train_command_for(model)
    module = load_torch(model, hint)
    if spread is None:
        spread = twin_card(model, hint).spread if stochastic else 1.0
    return DLPolicy(module, name=name, stochastic=stochastic, spread=spread)
