"""The ``human`` render mode: a pygame-ce window, imported only when one is opened."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt


class Window:
    """Shows RGB frames at ``fps`` frames per second; ``close()`` releases it."""

    def __init__(self, title: str, fps: int) -> None:
        try:
            import pygame
        except ImportError:
            raise ImportError("render_mode='human' needs pygame-ce: pip install 'cellular-ants-env[window]'") from None
        self.pygame: Any = pygame
        self.fps = fps
        self.title = title
        self.screen: Any = None
        self.clock: Any = None

    def show(self, frame: npt.NDArray[np.uint8]) -> None:
        pg = self.pygame
        if self.screen is None:
            pg.display.init()
            self.screen = pg.display.set_mode((frame.shape[1], frame.shape[0]))
            pg.display.set_caption(self.title)
            self.clock = pg.time.Clock()
        pg.event.pump()
        surface = pg.surfarray.make_surface(np.ascontiguousarray(frame.swapaxes(0, 1)))
        self.screen.blit(surface, (0, 0))
        pg.display.flip()
        self.clock.tick(self.fps)

    def close(self) -> None:
        if self.screen is not None:
            self.pygame.display.quit()
            self.screen = None
