"""Four draws of stage 2's random obstacle field (`--random-obstacles`, with the 2026-12-17 turn and
5 m shift, and the 2026-12-17 `--moving-obstacles 2`: each mover drawn at its start, with its path over
the first 40 s), as the trainer's first four environments start them, beside Table 3's fixed field;
below, four draws of 2026-12-17's layout (the same field with `--goal-obstacles 3`: three more random
shapes 2-6 m before random UAVs' goals, in orange; no movers); at the bottom, four draws of 2026-12-22's
`--scatter-obstacles` (that layout with the field's obstacles at places uniform over the disc the UAVs
cross instead of about stage 2's rings).

    python experiments/train/random_fields.py     (-> experiments/train/random_fields.png, a few s)
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes

from cacda_bench.model.geometry import Circle, Footprint
from cacda_bench.train.sim2d import Sim2D, Sim2DConfig

OUT = Path(__file__).with_name("random_fields.png")


def _draw(ax: Axes, shapes: list[Footprint], starts, goals, title: str, color: str = "0.15") -> None:
    for sh in shapes:
        if isinstance(sh, Circle):
            ax.add_patch(plt.Circle(sh.center, sh.radius, color=color))
        else:
            ax.add_patch(plt.Polygon(sh.vertices, color=color))
    ax.plot(*starts.T, "o", color="tab:green", ms=4, label="start")
    ax.plot(*goals.T, "x", color="tab:red", ms=5, label="goal")
    ax.set_title(title, fontsize=9)
    ax.set_aspect("equal")
    ax.set_xlim(-24, 24)
    ax.set_ylim(-24, 24)
    ax.tick_params(labelsize=7)


def _goal_row(axs: np.ndarray, label: str, scatter: bool) -> None:
    """Four draws of the random field with three goal obstacles (in orange), scattered or placed."""
    sim = Sim2D(Sim2DConfig(scene="stage2", n_envs=4, rotate=True, shift=5.0, random_obstacles=True,
                            goal_obstacles=3, scatter_obstacles=scatter))
    n_field = sim.footprints.size
    axs[0].axis("off")
    for e in range(4):
        n = int(sim.obstacles.present(e)[:n_field].sum())
        shapes = sim.obstacles.footprints(e)
        title = f"{label}, environment {e}"
        _draw(axs[e + 1], shapes[:n], sim.pos[e], sim.env_goals[e], title)
        _draw(axs[e + 1], shapes[n:], sim.pos[e], sim.env_goals[e], title, color="tab:orange")


def main() -> None:
    fixed = Sim2D(Sim2DConfig(scene="stage2", n_envs=1))
    sim = Sim2D(Sim2DConfig(scene="stage2", n_envs=4, rotate=True, shift=5.0, random_obstacles=True,
                            moving_obstacles=2))
    path = np.stack([sim.movers.positions(np.full(4, t)) for t in np.linspace(0.0, 40.0, 81)])  # (T, E, D, 2)
    fig, grid = plt.subplots(3, 5, figsize=(17, 11.4))
    axs = grid[0]
    _draw(axs[0], [o.shape for o in fixed.scene.obstacles], fixed.pos[0], fixed.env_goals[0],
          "stage 2 as Table 3 (our reconstruction)")
    for e in range(4):
        first = sim.movers.first
        n = int(sim.obstacles.present(e)[:first].sum())
        _draw(axs[e + 1], sim.obstacles.footprints(e)[:n], sim.pos[e], sim.env_goals[e],
              f"random field, environment {e} ({n} of {first} obstacles)")
        for j in range(sim.movers.size):
            axs[e + 1].add_patch(plt.Circle(sim.movers.start[e, j], sim.movers.radius[e, j], fill=False,
                                            color="tab:blue"))
            axs[e + 1].plot(*path[:, e, j].T, "-", color="tab:blue", lw=1,
                            label="moving obstacle, 0-40 s" if j == 0 else None)
    axs[1].legend(fontsize=7, loc="lower left")
    axs[0].legend(fontsize=7, loc="lower left")
    _goal_row(grid[1], "with --goal-obstacles 3", scatter=False)
    _goal_row(grid[2], "with --scatter-obstacles too", scatter=True)
    fig.tight_layout()
    fig.savefig(OUT, dpi=90)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
