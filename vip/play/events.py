"""Where pygame events come from: the real queue, or a script that posts synthetic events into it.

`ScriptedEvents` lets a test (or a demo) drive a whole session through pygame's own event queue:
`script(t0, t1)` returns the events due in the clock interval (t0, t1], which are posted with
`pygame.event.post` and read back with `pygame.event.get`, exactly the path a keyboard or a
joystick takes. Prompts ("press space") are answered with a synthetic SPACE press after
`prompt_delay_s` of waiting.
"""
from __future__ import annotations

from typing import Callable


def is_quit(pg, e) -> bool:
    return e.type == pg.QUIT or (e.type == pg.KEYDOWN and e.key == pg.K_ESCAPE)


def is_space(pg, e) -> bool:
    return e.type == pg.KEYDOWN and e.key == pg.K_SPACE


class PygameEvents:
    """The real event queue."""

    def __init__(self):
        import pygame

        self.pg = pygame

    def get(self, now_s: float, waiting_s: float | None = None) -> list:
        return self.pg.event.get()


class ScriptedEvents:
    """Synthetic events posted into pygame's queue as the (injected) clock passes their time."""

    def __init__(self, script: Callable[[float, float], list] | None = None, prompt_delay_s: float = 0.2):
        import pygame

        self.pg = pygame
        self.script = script
        self.prompt_delay_s = float(prompt_delay_s)
        self.t_last: float | None = None
        self.posted = 0

    def get(self, now_s: float, waiting_s: float | None = None) -> list:
        pg = self.pg
        if self.script is not None:
            t0 = now_s if self.t_last is None else self.t_last
            for e in self.script(t0, now_s) if now_s > t0 or self.t_last is None else []:
                pg.event.post(e)
                self.posted += 1
        self.t_last = now_s
        if waiting_s is not None and waiting_s >= self.prompt_delay_s:
            pg.event.post(pg.event.Event(pg.KEYDOWN, key=pg.K_SPACE, mod=0, unicode=" ", scancode=44))
            pg.event.post(pg.event.Event(pg.KEYUP, key=pg.K_SPACE, mod=0, unicode=" ", scancode=44))
        return pg.event.get()


def key_event(pg, down: bool, key: str):
    """A synthetic KEYDOWN/KEYUP for 'left' | 'right' | 'space' | 'escape'."""
    code = {"left": pg.K_LEFT, "right": pg.K_RIGHT, "space": pg.K_SPACE, "escape": pg.K_ESCAPE}[key]
    return pg.event.Event(pg.KEYDOWN if down else pg.KEYUP, key=code, mod=0, unicode="", scancode=0)


def axis_event(pg, value: float, axis: int = 0, joy: int = 0):
    """A synthetic JOYAXISMOTION of joystick `joy`, axis `axis`, to `value` ∈ [−1, 1]."""
    return pg.event.Event(pg.JOYAXISMOTION, joy=joy, instance_id=joy, axis=axis, value=float(value))
