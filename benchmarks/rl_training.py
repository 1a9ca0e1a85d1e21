"""Training time of the RL / imitation assistants at a profile's budgets, one after another.

    python benchmarks/rl_training.py [--profile quick|paper] [--models sac,ddpg,...] [override ...]

Each model is trained, flown solo, logged and registered exactly as by
`python -m vip.train model=rl/<kind> profile=<profile>` (same config composition, same trainer);
extra arguments are Hydra overrides (e.g. `data.mars.path=...`, `tracking.uri=...`). Prints, per
model, the wall minutes of training, the budget actually done (env steps, or epochs for BC), and
the solo flight (crashes, mean |θ|). One process, one torch thread: on a shared machine the
minutes depend on the load.
"""
from __future__ import annotations

import argparse
import time

from hydra import compose, initialize_config_dir

from vip.config import CONF_DIR
from vip.training.job import train

KINDS = ("sac", "ddpg", "sac_bc", "ddpg_bc", "sac_airl")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", default="quick", choices=("quick", "paper"))
    ap.add_argument("--models", default=",".join(KINDS))
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()
    rows = []
    for kind in args.models.split(","):
        with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
            cfg = compose("train", overrides=[f"model=rl/{kind}", f"profile={args.profile}", *args.overrides])
        t0 = time.perf_counter()
        r = train(cfg)
        wall = (time.perf_counter() - t0) / 60.0
        budget = f"{r['epochs']:.0f} epochs ({r['bc_transitions']:.0f} transitions)" if "epochs" in r \
            else f"{r['timesteps']:.0f} steps"
        rows.append((kind, r["train_minutes"], wall, budget, r["solo_crashes"], r["solo_mean_abs_theta_deg"]))
        print(f"[bench] {kind}: {r['train_minutes']:.2f} min training, {wall:.2f} min in all, {budget}, "
              f"solo crashes {r['solo_crashes']:.0f}, mean |θ| {r['solo_mean_abs_theta_deg']:.1f}°", flush=True)
    print(f"\nprofile {args.profile}")
    print(f"{'model':<10} {'train min':>9} {'total min':>9}  {'budget':<34} {'crashes':>7} {'mean|θ|°':>8}")
    for kind, tm, wall, budget, crashes, theta in rows:
        print(f"{kind:<10} {tm:>9.2f} {wall:>9.2f}  {budget:<34} {crashes:>7.0f} {theta:>8.1f}")
    print(f"{'all':<10} {sum(r[1] for r in rows):>9.2f} {sum(r[2] for r in rows):>9.2f}")


if __name__ == "__main__":
    main()
