"""How a training field's episodes are moved and redrawn (ours): a record that policy files carry, so
the bench's adapters read it without the trainer (the flying side never imports `train`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Layout:
    """How an obstacle field's episodes are moved and redrawn at every reset (ours; each field is the
    Sim2DConfig field of the same name). Stage plans, policy files and selections record the fields flat."""

    rotate: bool = False
    shift: float = 0.0
    random_obstacles: bool = False
    moving_obstacles: int = 0
    goal_obstacles: int = 0
    scatter_obstacles: bool = False
    goal_starts: float = 0.0

    @staticmethod
    def of(d: Mapping[str, Any]) -> Layout:
        """From a recorded dict; a file older than a field holds that field's default (the fixed layout)."""
        return Layout(bool(d.get("rotate", False)), float(d.get("shift", 0.0)),
                      bool(d.get("random_obstacles", False)), int(d.get("moving_obstacles", 0)),
                      int(d.get("goal_obstacles", 0)), bool(d.get("scatter_obstacles", False)),
                      float(d.get("goal_starts") or 0.0))

    @property
    def moved(self) -> bool:
        """True where episodes differ from the scene's one fixed layout."""
        return self.redrawn or self.moving_obstacles > 0 or self.goal_starts > 0.0

    @property
    def redrawn(self) -> bool:
        """True where every reset draws the starts, goals and static obstacles anew (the moving
        obstacles are drawn apart, and never move a start)."""
        return self.rotate or self.shift > 0.0 or self.random_obstacles or self.goal_obstacles > 0

    def fields(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


FIXED_LAYOUT = Layout()  # the scene's own layout, as the paper trains
