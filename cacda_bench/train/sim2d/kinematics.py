"""One policy step of every environment and UAV: motion (unicycle or world_lag), collisions, arrivals,
rewards and the next scans; compiled and parallel over environments."""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from cacda_bench.model.geometry import _point_polygon_distance
from cacda_bench.task.reward import (
    angular_term_c,
    collision_term_c,
    goal_term_c,
)
from cacda_bench.train.sim2d.config import ACTIVE, ARRIVED, COLLIDED, PARK
from cacda_bench.train.sim2d.lidar import _squares, cast


@njit(cache=True, parallel=True)
def _step(pos: np.ndarray, yaw: np.ndarray, vel: np.ndarray, status: np.ndarray,
          actions: np.ndarray, goals: np.ndarray, prev_dist: np.ndarray, prev_dn: np.ndarray,
          prev_do: np.ndarray, lidar: np.ndarray, do_lidar: bool, angles: np.ndarray, max_range: float,
          kind: np.ndarray, circ: np.ndarray, verts: np.ndarray, start: np.ndarray,
          bound: np.ndarray, dt: float, a_v: float, a_w: float, rew_cfg: np.ndarray,
          terms: np.ndarray, collision_terminal: bool, world_lag: bool, vxy: np.ndarray,
          ring: bool, alt: np.ndarray, slope: np.ndarray, ring_cfg: np.ndarray) -> None:
    """One policy step of every environment (in parallel over environments). vel holds what the
    observation reports, [forward speed, yaw rate]; vxy the world-frame velocity. With `ring`,
    scans see other UAVs through the tilted ring plane: altitudes alt (E, N), slope (E, N, 2) the
    tilt's white residual on entry and the ring's whole slope on return, ring_cfg [ring height,
    hull half height (inf: full visibility), alpha / g, beta / g]. The obstacles are per environment
    (obstacles.EnvObstacles' arrays: kind (E, F), circ (E, F, 3), verts (E, V, 2), start (E, F + 1),
    bound (E, F, 3))."""
    E, N = status.shape
    R_d, d_g, k_g, R_c, R_s, k_w, w_m, d_e = (rew_cfg[0], rew_cfg[1], rew_cfg[2], rew_cfg[3],
                                               rew_cfg[4], rew_cfg[5], rew_cfg[6], rew_cfg[7])
    d_c, k_p, d_p = rew_cfg[8], rew_cfg[9], rew_cfg[10]
    for e in prange(E):
        for i in range(N):
            terms[e, i, :] = 0.0
            if status[e, i] != ACTIVE:
                continue
            v_cmd, w_cmd = actions[e, i, 0], actions[e, i, 1]
            vx0, vy0 = vxy[e, i, 0], vxy[e, i, 1]
            vel[e, i, 1] += a_w * (w_cmd - vel[e, i, 1])
            c, s = math.cos(yaw[e, i]), math.sin(yaw[e, i])
            if world_lag:
                vxy[e, i, 0] += a_v * (v_cmd * c - vxy[e, i, 0])
                vxy[e, i, 1] += a_v * (v_cmd * s - vxy[e, i, 1])
            else:
                vel[e, i, 0] += a_v * (v_cmd - vel[e, i, 0])
                vxy[e, i, 0] = vel[e, i, 0] * c
                vxy[e, i, 1] = vel[e, i, 0] * s
            pos[e, i, 0] += vxy[e, i, 0] * dt
            pos[e, i, 1] += vxy[e, i, 1] * dt
            y = yaw[e, i] + vel[e, i, 1] * dt
            yaw[e, i] = math.atan2(math.sin(y), math.cos(y))
            if world_lag:  # the bench's observation: the world velocity along the new heading
                vel[e, i, 0] = math.cos(yaw[e, i]) * vxy[e, i, 0] + math.sin(yaw[e, i]) * vxy[e, i, 1]
            if ring:  # the ring's slope: tilted by the acceleration and the drag (visibility.json)
                ax, ay = (vxy[e, i, 0] - vx0) / dt, (vxy[e, i, 1] - vy0) / dt
                slope[e, i, 0] += ring_cfg[2] * ax + ring_cfg[3] * vxy[e, i, 0]
                slope[e, i, 1] += ring_cfg[2] * ay + ring_cfg[3] * vxy[e, i, 1]
        obst = np.empty(N)
        for i in range(N):
            best = math.inf
            for k in range(kind.shape[1]):
                if kind[e, k] == 0:
                    d = max(0.0, math.hypot(pos[e, i, 0] - circ[e, k, 0], pos[e, i, 1] - circ[e, k, 1])
                            - circ[e, k, 2])
                else:
                    d = _point_polygon_distance(pos[e, i, 0], pos[e, i, 1], verts[e], start[e, k],
                                                start[e, k + 1], 0.0, 0.0)
                best = min(best, d)
            obst[i] = best
        for i in range(N):
            if status[e, i] != ACTIVE:
                continue
            dn = math.inf
            for j in range(N):
                if j != i:
                    dn = min(dn, math.hypot(pos[e, i, 0] - pos[e, j, 0], pos[e, i, 1] - pos[e, j, 1]))
            dist = math.hypot(pos[e, i, 0] - goals[e, i, 0], pos[e, i, 1] - goals[e, i, 1])
            terms[e, i, 0] = goal_term_c(prev_dist[e, i], dist, R_d, d_g, k_g)
            terms[e, i, 1] = collision_term_c(prev_dn[e, i], dn, obst[i], R_c, R_s, d_e, prev_do[e, i], d_c,
                                              k_p, d_p)
            terms[e, i, 2] = angular_term_c(actions[e, i, 1], k_w, w_m)
            prev_dist[e, i] = dist
            prev_dn[e, i] = dn
            prev_do[e, i] = obst[i]
            if dn <= 2.0 * R_s or obst[i] <= R_s:
                if collision_terminal:
                    status[e, i] = COLLIDED
            elif dist < d_g:
                status[e, i] = ARRIVED
        for i in range(N):  # after every check, so both parties of a collision see it
            if status[e, i] == COLLIDED and pos[e, i, 0] < PARK:
                pos[e, i, 0] = PARK + 3.0 * i
                pos[e, i, 1] = PARK
        if do_lidar:
            sq = np.empty((N, 4, 2))
            _squares(pos[e], yaw[e], sq)
            for i in range(N):
                for f in range(lidar.shape[2] - 1):
                    lidar[e, i, f, :] = lidar[e, i, f + 1, :]
                buf = np.empty(angles.shape[0])
                cast(pos[e, i, 0], pos[e, i, 1], yaw[e, i], angles, max_range, kind[e], circ[e], verts[e],
                     start[e], bound[e], sq, i, buf, alt[e], alt[e, i] + ring_cfg[0], slope[e, i, 0],
                     slope[e, i, 1], ring_cfg[1])
                for b in range(angles.shape[0]):
                    lidar[e, i, lidar.shape[2] - 1, b] = buf[b]
