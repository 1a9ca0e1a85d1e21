"""Engine benchmark: one cell with stand-in networks of the study's sizes (random weights).

pilot      4-layer LSTM(100) + FC [100, 100, 100] over an 11-sample (0.2-s) window at 50 Hz
assistant  SB3-sized SAC actor, MLP 256×256, on the current state at 50 Hz
predictor  2 × GRU(100) + dense over a 50-sample (1.0-s) window at 50 Hz

Prints wall seconds per cell, physics steps per second, and the ratio of total wall time to the
time spent inside the three networks' forward calls (1.0 = no overhead at all). Modes:
  always     every network evaluated at every update, the LSTM flying (3 trials)
  always-30  the same with 30 trials per cell (one batched call serves all trials)
  gated      crash predictor evaluated only where it can change the decision (12° < |θ| ≤ 15°);
             a PD pilot/assistant in control so the pendulum stays mostly upright, the stand-in
             pilot and assistant networks still evaluated at every update.
Usage: python benchmarks/engine.py [--repeats 3]
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from torch import nn

from vip.policies.analytic import PDAssistant, PDPilot
from vip.sim.policy import OMEGA, THETA, StatelessPolicy, window_samples
from vip.sim.engine import CrashGate, TrialParams, simulate
from vip.sim.physics import PhysicsParams


class LSTMPilotNet(nn.Module):
    def __init__(self):
        super().__init__()
        self.rnn = nn.LSTM(3, 100, num_layers=4, batch_first=True)
        self.fc = nn.Sequential(nn.Linear(100, 100), nn.Tanh(), nn.Linear(100, 100), nn.Tanh(),
                                nn.Linear(100, 100), nn.Tanh(), nn.Linear(100, 1))

    def forward(self, x):
        out, _ = self.rnn(x)
        return self.fc(out[:, -1])


class CrashGRUNet(nn.Module):
    def __init__(self):
        super().__init__()
        self.rnn = nn.GRU(4, 100, num_layers=2, batch_first=True)
        self.fc = nn.Sequential(nn.Linear(100, 100), nn.ReLU(), nn.Linear(100, 1), nn.Sigmoid())

    def forward(self, x):
        out, _ = self.rnn(x)
        return self.fc(out[:, -1])


def sac_actor():
    return nn.Sequential(nn.Linear(3, 256), nn.ReLU(), nn.Linear(256, 256), nn.ReLU(), nn.Linear(256, 1),
                         nn.Tanh())


class Timed(StatelessPolicy):
    """A network policy that counts its own forward time; optionally a PD law flies instead."""

    def __init__(self, net, features, rate_hz, window_s, include_current=True, shadow=None, squash=True):
        self.net, self.features, self.shadow, self.squash = net.eval(), features, shadow, squash
        self.sample_rate_hz, self.window_s, self.future_s, self.name = rate_hz, window_s, 0.0, "stand-in"
        self._w = window_samples(window_s, rate_hz, include_current)
        self.seconds = 0.0
        self.calls = 0

    @property
    def window_samples(self):
        return self._w

    def reset(self, n_trials, rngs):
        super().reset(n_trials, rngs)
        if self.shadow is not None:
            self.shadow.reset(n_trials, rngs)

    def act(self, window, rows):
        t = time.perf_counter()
        x = torch.from_numpy(self.features(window).astype(np.float32))
        with torch.inference_mode():
            y = self.net(x).numpy()[:, 0]
        self.seconds += time.perf_counter() - t
        self.calls += 1
        if self.shadow is not None:
            return self.shadow.act(window, rows)
        return np.tanh(y) if self.squash else y


def dl_features(w):
    return w[:, :, :3]


def rl_features(w):
    now = w[:, -1]
    return np.stack([np.cos(now[:, THETA]), np.sin(now[:, THETA]), now[:, OMEGA]], axis=1)


def crash_features(w):
    return w[:, :, [1, 0, 2, 3]]


def cell(mode: str, n_trials: int):
    torch.manual_seed(0)
    shadow = mode == "gated"
    pilot = Timed(LSTMPilotNet(), dl_features, 50.0, 0.2, shadow=PDPilot() if shadow else None)
    assistant = Timed(sac_actor(), rl_features, 50.0, 0.0, shadow=PDAssistant() if shadow else None,
                      squash=False)
    predictor = Timed(CrashGRUNet(), crash_features, 50.0, 1.0, include_current=False, squash=False)
    gate = CrashGate(predictor, evaluate="gated" if mode == "gated" else "always")
    trial = TrialParams(n_trials=n_trials, duration_s=30.0, seed=0)
    t = time.perf_counter()
    log = simulate(PhysicsParams(), trial, pilot, assistant, gate)
    wall = time.perf_counter() - t
    net = pilot.seconds + assistant.seconds + predictor.seconds
    upright = float(np.mean(np.abs(np.degrees(log.theta_rad)) < 12.0))
    return {"wall_s": wall, "net_s": net, "steps_per_s": n_trials * log.n_steps / wall,
            "pilot_s": pilot.seconds, "assistant_s": assistant.seconds, "predictor_s": predictor.seconds,
            "predictor_calls": predictor.calls, "crashes": int(log.crash.sum()), "upright": upright}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=3, help="best of N per mode")
    args = ap.parse_args()
    torch.set_num_threads(1)
    cell("always", 3)  # warm-up (first torch calls allocate)
    results = {}
    for mode, n in (("always", 3), ("always-30", 30), ("gated", 3)):
        runs = [cell(mode.split("-")[0], n) for _ in range(args.repeats)]
        results[mode] = min(runs, key=lambda r: r["wall_s"])
    print(f"{'mode':<10} {'trials':>6} {'wall s':>8} {'net s':>7} {'wall/net':>8} {'steps/s':>10} "
          f"{'pilot s':>8} {'asst s':>7} {'pred s':>7} {'pred calls':>10} {'upright':>8}")
    for mode, r in results.items():
        n = 30 if mode == "always-30" else 3
        print(f"{mode:<10} {n:>6} {r['wall_s']:>8.2f} {r['net_s']:>7.2f} {r['wall_s'] / r['net_s']:>8.2f} "
              f"{r['steps_per_s']:>10.0f} {r['pilot_s']:>8.2f} {r['assistant_s']:>7.2f} {r['predictor_s']:>7.2f} "
              f"{r['predictor_calls']:>10d} {r['upright']:>8.2f}")
    ratio = results["always-30"]["wall_s"] / results["always"]["wall_s"]
    print(f"30-trial cell / 3-trial cell wall: {ratio:.2f}× (serial would be 10×; budget ≤ 4×)")
    print(f"gated 3 × 30-s cell: {results['gated']['wall_s']:.2f} s (budget ≤ 2 s)")
    print("budget wall/net ≤ 1.5 in every mode")


if __name__ == "__main__":
    main()
