"""How closely the interactive loop keeps time on the real clock (headless display).

Per pace: a solo PD-pilot trial on `RealClock`, printing the clock seconds it took against the
ideal (pendulum seconds / time_scale), frames rendered, the largest lag behind the clock in
steps, the most steps caught up in one frame and any slip. Tests check the lock on a simulated
clock only; on a shared machine these figures move with the load.
    python benchmarks/play.py [--duration 1.0] [--scales 1 0.25] [--fps 60]
"""
from __future__ import annotations

import argparse
import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import pygame  # noqa: E402

from vip.play.clock import RealClock  # noqa: E402
from vip.play.display import Display, DisplayParams  # noqa: E402
from vip.play.events import ScriptedEvents  # noqa: E402
from vip.play.input import PolicyInput  # noqa: E402
from vip.play.realtime import RealtimeTrial, TrialSpec  # noqa: E402
from vip.policies.analytic import PDPilot  # noqa: E402
from vip.sim.physics import PhysicsParams  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=1.0, help="pendulum seconds per trial")
    ap.add_argument("--scales", type=float, nargs="+", default=[1.0, 0.25])
    ap.add_argument("--fps", type=float, default=60.0)
    args = ap.parse_args()
    pygame.init()
    print(f"{'scale':>6} {'steps':>6} {'ideal_s':>8} {'clock_s':>8} {'error_s':>8} {'frames':>6} "
          f"{'max_lag':>7} {'max_per_frame':>13} {'slip_s':>6}")
    for scale in args.scales:
        spec = TrialSpec(mode="solo", duration_s=args.duration, prompts=False, fps=args.fps, time_scale=scale)
        r = RealtimeTrial(PhysicsParams(), spec, PolicyInput(PDPilot()), RealClock(), ScriptedEvents(None),
                          display=Display(DisplayParams())).run()
        m, ideal = r.meta, args.duration / scale
        print(f"{scale:6g} {m['n_steps']:6d} {ideal:8.3f} {m['wall_s']:8.3f} {m['wall_s'] - ideal:8.3f} "
              f"{m['frames']:6d} {m['max_lag_steps']:7.2f} {m['max_steps_per_frame_used']:13d} {m['slip_s']:6.3f}")
    pygame.quit()


if __name__ == "__main__":
    main()
