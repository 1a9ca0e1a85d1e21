"""Interactive VIP for people and the two-session human-subject study (paper §5.2).

Modules, one idea each: `clock` (real or simulated time), `events` (pygame's queue or a script
posting synthetic events into it), `input` (joystick/keys or a simulated person), `display`
(random dots or pendulum, arrow cues), `realtime` (one trial, physics locked to the clock, each
step the engine's kernel `vip.sim.coperf`), `store` (trial files), `protocol` (sessions, tasks,
assignment, resume), `survey`, `tracking` (MLflow), `app` (the `python -m vip.play` entry).
"""
