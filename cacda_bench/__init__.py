"""cacda_bench: a MuJoCo multirotor testbench with an emulated PX4 cascade for evaluating
multi-UAV collision avoidance (CACDA-CRL, CACDA-DRL, PPO-NC, NH-ORCA).

`parallel_env(scene=...)` is the PettingZoo entry point; `Sim` is the simulator underneath.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"
__all__ = ["Sim", "parallel_env"]

if TYPE_CHECKING:
    from cacda_bench.env.parallel import CacdaParallelEnv
    from cacda_bench.sim.world import Sim


def parallel_env(scene: str = "hover", **kwargs: Any) -> CacdaParallelEnv:
    """The paper's task in `scene` as a PettingZoo ParallelEnv (lazy import keeps `import
    cacda_bench` cheap)."""
    from cacda_bench.env.parallel import parallel_env as make

    return make(scene, **kwargs)


def __getattr__(name: str) -> Any:
    if name == "Sim":
        from cacda_bench.sim.world import Sim

        return Sim
    raise AttributeError(name)
