"""Table 5's metrics and the field's usual companions, computed once for every method alike.

Inputs are a trial's record: the UAVs' positions sampled at `rate_hz` (world ENU, m),
their arrival times (NaN if never), the collision events, and the scene's start/goal.

- ANC: eq. 9 collision events (UAV–UAV and UAV–obstacle) per trial;
- Time: mean arrival time over the UAVs that arrived (arrival: within d_g = 0.5 m of the goal), s;
- Jerk (Table 5's, `jerk`): mean magnitude of the horizontal jerk of the flown ground-truth
  track at the bench's 50 Hz monitor rate (a Gazebo/ROS odometry log's rate), no filter,
  third-order backward differences, averaged over each UAV's samples from start to arrival (or to
  the end); exact for polynomials up to degree 3. The paper gives no definition; why horizontal
  and why this rate: experiments/table5/jerk.md. Beside it, each named: `jerk_3d`, the 3-D jerk
  at 10 Hz (the vertical part is the height loop's answer to §4.1's N(0, 0.1 m) height noise and
  reads ~4 m/s³ for every method), and `jerk_xy`, the horizontal jerk at 10 Hz;
- success rate: fraction of UAVs that arrived;
- minimum separation: smallest UAV–UAV centre distance, m;
- path-length ratio: flown path length ÷ straight start–goal distance, mean over arrived UAVs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

JERK_RATE_HZ = 50.0  # Table 5's jerk
JERK_AUX_HZ = 10.0  # jerk_3d, jerk_xy


@dataclass(frozen=True)
class TrialMetrics:
    anc: int
    uav_uav: int
    uav_obstacle: int
    contacts: int
    time: float  # s, mean over arrived UAVs (NaN if none)
    jerk: float  # m/s^3, Table 5's: horizontal, 50 Hz
    jerk_3d: float  # m/s^3, 3-D, 10 Hz
    jerk_xy: float  # m/s^3, horizontal, 10 Hz
    success_rate: float
    min_separation: float  # m
    path_length_ratio: float
    arrival_times: tuple[float, ...]  # s per UAV, NaN = not arrived


def jerk_series(p: np.ndarray, rate_hz: float) -> np.ndarray:
    """Jerk magnitudes (T−3,) of positions (T, d) sampled at rate_hz, third backward differences."""
    h = 1.0 / rate_hz
    j = (p[3:] - 3.0 * p[2:-1] + 3.0 * p[1:-2] - p[:-3]) / h**3
    return np.linalg.norm(j, axis=1)


def resample(track: np.ndarray, rate_hz: float, target_hz: float) -> np.ndarray:
    step = rate_hz / target_hz
    k = round(step)
    if abs(k - step) > 1e-9 or k < 1:
        raise ValueError(f"sample rate {rate_hz} Hz is not a whole multiple of {target_hz} Hz")
    return track[::k]


def trial_metrics(tracks: np.ndarray, rate_hz: float, arrival_times: np.ndarray,
                  starts: np.ndarray, goals: np.ndarray, uav_uav: int, uav_obstacle: int,
                  contacts: int, min_separation: float) -> TrialMetrics:
    """tracks (T, n, 3) m at rate_hz from t = 0 (or (T, n, 2): no vertical jerk); arrival_times
    (n,) s or NaN."""
    n = tracks.shape[1]
    arrived = np.isfinite(arrival_times)
    jerks, jerks_3d, jerks_xy = [], [], []
    ratios = []
    for i in range(n):
        end = len(tracks)
        if arrived[i]:
            end = min(end, round(float(arrival_times[i]) * rate_hz) + 1)
        tr = resample(tracks[:end, i, :2], rate_hz, JERK_RATE_HZ)
        if len(tr) >= 4:
            jerks.append(jerk_series(tr, JERK_RATE_HZ))
        tr = resample(tracks[:end, i], rate_hz, JERK_AUX_HZ)
        if len(tr) >= 4:
            jerks_3d.append(jerk_series(tr, JERK_AUX_HZ))
            jerks_xy.append(jerk_series(tr[:, :2], JERK_AUX_HZ))
        if arrived[i]:
            length = float(np.sum(np.hypot(*np.diff(tracks[:end, i, :2], axis=0).T)))
            ratios.append(length / float(np.linalg.norm(goals[i] - starts[i])))
    def mean(js: list[np.ndarray]) -> float:
        return float(np.mean(np.concatenate(js))) if js else float("nan")

    return TrialMetrics(
        anc=uav_uav + uav_obstacle,
        uav_uav=uav_uav,
        uav_obstacle=uav_obstacle,
        contacts=contacts,
        time=float(np.mean(arrival_times[arrived])) if arrived.any() else float("nan"),
        jerk=mean(jerks),
        jerk_3d=mean(jerks_3d),
        jerk_xy=mean(jerks_xy),
        success_rate=float(np.mean(arrived)),
        min_separation=float(min_separation),
        path_length_ratio=float(np.mean(ratios)) if ratios else float("nan"),
        arrival_times=tuple(float(a) for a in arrival_times),
    )
