"""What a participant sees: a pendulum or a random-dot display, arrow cues, time left, prompts.

Rendering follows REF's PyVIP (600 × 600 px, white background, black discs, dark-red (139, 0, 0)
arrow cues), with two deliberate changes, both configurable:

* the dot field is centred in the window (REF centred it on the pendulum base at y = 540 px with
  a 220-px radius, so its lower half was off-screen);
* the cue is a filled arrow (head + shaft) rather than a 30-px triangle, so it is visible in
  peripheral vision while watching the dots;
* every prompt ("Press space to start", the crash pause) names the keys at the bottom of the
  window (`keys`), so a first-time participant needs no instructions sheet.

Random dots (`RandomDots`): `n_dots` positions uniform in the unit disc. Every frame all dots
rotate about the centre by −Δθ (the change of the pendulum angle since the last frame; a
clockwise turn on screen for increasing θ, as in REF), then the `n − floor(n·coherence/100)`
first rows are redrawn uniformly in the disc and the rows are shuffled, so a different random
share is re-randomised next frame. Only the coherent share carries the motion signal.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

BLACK = (0, 0, 0)
WHITE = (255, 255, 255)
ARROW_RGB = (139, 0, 0)
BOUNDS_RGB = (220, 30, 30)
HINT_RGB = (90, 90, 90)
KEYS = ("Keys: left / right arrow (or the joystick) push the pendulum,",
        "space starts a trial and continues after a crash, Esc quits.")


@dataclass(frozen=True)
class DisplayParams:
    """Config `display` (units in the names)."""

    mode: str = "dots"                # dots | pendulum
    n_dots: int = 100
    coherence_pct: float = 50.0
    size_px: int = 600
    dot_radius_px: int = 10
    field_radius_px: int = 230
    field_center_y_px: int = 330
    pendulum_length_px: int = 200
    arrow_y_px: int = 130
    arrow_head_px: int = 40
    arrow_shaft_px: int = 60
    show_time: bool = True
    show_metadata: bool = False
    caption: str = "VIP"
    keys: tuple[str, ...] = KEYS      # shown under every prompt; () for none


def unit_disc(rng: np.random.Generator, n: int) -> np.ndarray:
    """n points uniform in the unit disc, (n, 2) as (x, y) (REF: angle U(0, 2π), radius √U)."""
    a = rng.uniform(0.0, 2.0 * np.pi, n)
    r = np.sqrt(rng.uniform(0.0, 1.0, n))
    return np.stack([r * np.sin(a), r * np.cos(a)], axis=1)


class RandomDots:
    """The random-dot kinematogram's state (unit-disc coordinates, y down on screen)."""

    def __init__(self, n_dots: int, coherence_pct: float, rng: np.random.Generator, theta_rad: float = 0.0):
        if not 0.0 <= coherence_pct <= 100.0:
            raise ValueError(f"coherence_pct={coherence_pct!r} is invalid: expected a value in [0, 100]")
        self.rng = rng
        self.n = int(n_dots)
        self.n_coherent = int(math.floor(self.n * coherence_pct / 100.0))
        self.pos = unit_disc(rng, self.n)
        self.theta_prev = float(theta_rad)

    def update(self, theta_rad: float) -> np.ndarray:
        """One frame: rotate by −Δθ, re-randomise the non-coherent share, shuffle; returns positions."""
        r = -(float(theta_rad) - self.theta_prev)
        self.theta_prev = float(theta_rad)
        c, s = math.cos(r), math.sin(r)
        self.pos = self.pos @ np.array([[c, -s], [s, c]])
        n_new = self.n - self.n_coherent
        if n_new:
            self.pos[:n_new] = unit_disc(self.rng, n_new)
        self.pos = self.pos[self.rng.permutation(self.n)]
        return self.pos

    def reset(self, theta_rad: float) -> None:
        """After a crash the display does not spin by the jump to the reset angle."""
        self.theta_prev = float(theta_rad)


class Display:
    """A pygame window (or the dummy video driver's surface) for one participant."""

    def __init__(self, params: DisplayParams, rng: np.random.Generator | None = None):
        import pygame

        self.pg = pygame
        self.p = params
        if params.mode not in ("dots", "pendulum"):
            raise ValueError(f"display.mode={params.mode!r} is invalid: expected 'dots' or 'pendulum'")
        pygame.display.init()
        pygame.font.init()
        self.screen = pygame.display.set_mode((params.size_px, params.size_px))
        pygame.display.set_caption(params.caption)
        self.font = pygame.font.Font(None, 30)
        self.small = pygame.font.Font(None, 22)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.dots: RandomDots | None = None
        self.last_dots_px: np.ndarray | None = None

    # -- trial lifecycle ----------------------------------------------------------------------
    def start_trial(self, theta_rad: float, rng: np.random.Generator | None = None) -> None:
        if self.p.mode == "dots":
            self.dots = RandomDots(self.p.n_dots, self.p.coherence_pct, rng or self.rng, theta_rad)

    def on_reset(self, theta_rad: float) -> None:
        if self.dots is not None:
            self.dots.reset(theta_rad)

    # -- drawing ------------------------------------------------------------------------------
    def frame(self, theta_rad: float, arrow: int, time_left_s: float, metadata: dict | None = None) -> None:
        """Draw one frame and flip: the scene, the cue (arrow ∈ {−1, 0, +1}), the text."""
        pg, p = self.pg, self.p
        self.screen.fill(WHITE)
        if p.mode == "dots":
            self._dots(theta_rad)
        else:
            self._pendulum(theta_rad)
        if arrow:
            self._arrow(int(np.sign(arrow)))
        if p.show_time:
            self.screen.blit(self.font.render(f"Time left: {max(time_left_s, 0.0):.1f} s", True, BLACK), (20, 40))
        if p.show_metadata and metadata:
            y = 70
            for k, v in metadata.items():
                self.screen.blit(self.small.render(f"{k}: {v}", True, BLACK), (20, y))
                y += 20
        pg.display.flip()

    def _dots(self, theta_rad: float) -> None:
        if self.dots is None:
            self.start_trial(theta_rad)
        pos = self.dots.update(theta_rad)
        cx, cy, s = self.p.size_px / 2, self.p.field_center_y_px, self.p.field_radius_px
        px = np.column_stack([pos[:, 0] * s + cx, pos[:, 1] * s + cy])
        self.last_dots_px = px
        circle, screen, r = self.pg.draw.circle, self.screen, self.p.dot_radius_px
        for xy in np.rint(px).astype(int).tolist():
            circle(screen, BLACK, xy, r)

    def _pendulum(self, theta_rad: float) -> None:
        pg, p = self.pg, self.p
        bx, by = p.size_px / 2, p.size_px - 60
        pg.draw.rect(self.screen, BLACK, pg.Rect(bx - 50, by, 100, 20))
        tip = (bx + p.pendulum_length_px * math.sin(theta_rad), by - p.pendulum_length_px * math.cos(theta_rad))
        pg.draw.line(self.screen, BLACK, (bx, by), tip, 5)
        pg.draw.circle(self.screen, BLACK, (int(tip[0]), int(tip[1])), 10)

    def _arrow(self, direction: int) -> None:
        """Right arrow near the right edge for +1, left arrow near the left edge for −1."""
        p, y, h, L = self.p, self.p.arrow_y_px, self.p.arrow_head_px, self.p.arrow_shaft_px
        tip_x = p.size_px - 30 if direction > 0 else 30
        back = tip_x - direction * h
        head = [(tip_x, y), (back, y - h // 2), (back, y + h // 2)]
        self.pg.draw.polygon(self.screen, ARROW_RGB, head)
        x0, x1 = sorted((back, back - direction * L))
        self.pg.draw.rect(self.screen, ARROW_RGB, self.pg.Rect(x0, y - h // 6, x1 - x0 + 1, h // 3))

    def message(self, lines: list[str] | str) -> None:
        """A full-screen prompt ("Press space to start …")."""
        lines = [lines] if isinstance(lines, str) else list(lines)
        self.screen.fill(WHITE)
        y = self.p.size_px // 2 - 20 * len(lines)
        for line in lines:
            img = self.font.render(line, True, BLACK)
            self.screen.blit(img, ((self.p.size_px - img.get_width()) // 2, y))
            y += 40
        y = self.p.size_px - 24 * len(self.p.keys) - 16
        for line in self.p.keys:
            img = self.small.render(line, True, HINT_RGB)
            self.screen.blit(img, ((self.p.size_px - img.get_width()) // 2, y))
            y += 24
        self.pg.display.flip()

    def screenshot(self, path) -> None:
        self.pg.image.save(self.screen, str(path))

    def pixels(self) -> np.ndarray:
        """The current frame as an (H, W, 3) uint8 array (for checks)."""
        return np.transpose(self.pg.surfarray.array3d(self.screen), (1, 0, 2)).copy()

    def close(self) -> None:
        self.pg.display.quit()
