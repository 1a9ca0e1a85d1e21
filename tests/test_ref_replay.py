"""REF's own co-performance log replayed through `follow=ref` (vip.sim.trigger.RefFollower).

The reference implementation's trial log (one row per frame, plus an initial row and a row per
reset) records the pilot's and the assistant's raw outputs, who acted, the crash probability and
REF's "still reacting" flag. Feeding its pilot and assistant actions, its clock and its accept
decisions through the ref rule must reproduce which action REF executed on every frame: the
executed deflection is that action plus REF's U(−0.05, 0.05) noise (then clipped). The log is
reference material read from the shared folder, not project data: the test skips without it.
"""
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from vip.sim.trigger import ACTOR_ASSISTANT, RefFollower

REF_DIR = Path(os.environ.get("VIP_REF_DIR") or Path(__file__).resolve().parents[2] / "shared" / "reference" / "refvip-trials")
COPERF = REF_DIR / "coperf_lstm_good_sac_airl_300k_crashpred_trial1.csv"
NOISE = 0.05  # REF's NOISE_DEVIATION_SUGGESTION
TAU_S, JITTER_S = 0.4, 0.05  # REF's HUMAN_REACTION_TIME and its noise
SAFE_DEG, DANGER_DEG, THRESHOLD = 12.0, 15.0, 0.8


def ref_frames() -> pd.DataFrame:
    if not COPERF.exists():
        pytest.skip(f"REF trial log not found at {COPERF} (reference material outside the repository)")
    raw = pd.read_csv(COPERF)
    raw.columns = ["time", "theta", "omega", "d", "who", "pilot", "assistant", "destab", "p", "reacting"]
    raw["theta_before"] = raw["theta"].shift(1)  # the state the frame's decision saw
    frames = raw.iloc[1:][raw["who"].iloc[1:] != 0].copy()
    a = frames["theta_before"].abs()
    frames["triggered"] = ((frames["p"] > THRESHOLD) & (a > SAFE_DEG)) | (a > DANGER_DEG)
    return frames.reset_index(drop=True)


def replay(frames: pd.DataFrame, double_pop: bool = True):
    """The ref rule's source action (before noise) for every frame, and its branch per frame."""
    n = len(frames)
    f = RefFollower(1, acceptance_prob=0.5, frame_rate_hz=60.0, n_steps=n, pilot_noise=True)
    hist = frames["assistant"].to_numpy()[None, :]
    src, actor, queued = np.empty(n), np.empty(n, dtype=int), np.zeros(n, dtype=bool)
    for k, r in enumerate(frames.itertuples()):
        # τ: REF drew it afresh per frame in [0.35, 0.45]; take the draw its flag shows was made.
        tau = TAU_S + JITTER_S if r.reacting == 1 else TAU_S - JITTER_S
        accept_u = 0.0 if r.who == ACTOR_ASSISTANT else 1.0
        tail = int(f.tail[0])
        if not double_pop:
            length = f.tail[0] - f.head[0]
        d, a = f.execute(k, np.array([bool(r.triggered)]), np.array([r.pilot]), hist, np.array([accept_u]),
                         np.zeros(1), np.array([tau]), t_s=np.array([r.time]))
        if not double_pop and a[0] == ACTOR_ASSISTANT and length >= 1:  # variant: one pop per step
            f.head[0] -= 2 if length >= 2 else 1
            d = np.array([f.queue[0, f.head[0]]])
            f.head[0] += 1
        src[k], actor[k], queued[k] = d[0], a[0], f.tail[0] > tail
    return src, actor, queued


def test_reconstructed_trigger_covers_every_frame_ref_treated_as_triggered():
    frames = ref_frames()
    helped = (frames["who"] == ACTOR_ASSISTANT) | (frames["reacting"] == 1)
    assert helped.sum() > 50
    assert not (helped & ~frames["triggered"]).any()


def test_replay_reproduces_who_acted_and_what_was_executed_on_every_frame():
    frames = ref_frames()
    src, actor, queued = replay(frames)
    assert (actor == frames["who"].to_numpy()).all()
    assert (queued == (frames["reacting"] == 1).to_numpy()).all()
    executed = frames["d"].to_numpy()
    gap = np.abs(executed - np.clip(src, -1, 1))
    assert gap.max() <= NOISE + 1e-9, frames.assign(src=src, gap=gap)[gap > NOISE]
    accepted = actor == ACTOR_ASSISTANT
    assert accepted.sum() > 30  # the log exercises the queue many times


def test_a_single_pop_queue_does_not_reproduce_it():
    """The test can tell rules apart: REF's queue pops twice per accepted frame."""
    frames = ref_frames()
    src, _, _ = replay(frames, double_pop=False)
    gap = np.abs(frames["d"].to_numpy() - np.clip(src, -1, 1))
    assert (gap > NOISE + 1e-9).sum() >= 3
