"""Topic names and rates shared by the MCAP sink, the Rerun sink and the replay."""

from __future__ import annotations

from pathlib import Path

# a Foxglove layout for these topics (package data): a 3D panel following `world` with the scene, paths,
# collisions and scans, uav0's vertical velocity against its setpoint, its motors, the events and metrics
FOXGLOVE_LAYOUT = Path(__file__).resolve().parent / "foxglove_layout.json"

TF = "/tf"  # foxglove.FrameTransforms: world -> uav{i}, world -> dynamic{k}, at the monitor rate
SCENE = "/scene"  # foxglove.SceneUpdate: obstacles, goals, the UAVs' and moving obstacles' bodies, once
PATHS = "/paths"  # foxglove.SceneUpdate: each second, each UAV's path over that second (kept: they add up)
COLLISIONS = "/collisions"  # foxglove.SceneUpdate: a marker per eq. 9 collision, where it happened (kept)
EVENTS = "/events/collision"  # JSON, one message per eq. 9 event or contact
METRICS = "/trial/metrics"  # JSON, once at the end
ULOG_RATES_HZ = {  # PX4's default logger profile (logged_topics.cpp): 100 ms / 20 ms topics
    "local_position": 10.0,
    "attitude_setpoint": 20.0,
    "rates_setpoint": 50.0,
    "actuator_motors": 10.0,
}


def scan(i: int) -> str:
    return f"/uav{i}/scan"  # foxglove.LaserScan at the scan rate (1025 beams)


def setpoint(i: int) -> str:
    return f"/uav{i}/offboard/setpoint"  # JSON: SET_POSITION_TARGET_LOCAL_NED as sent


def px4(i: int, topic: str) -> str:
    return f"/uav{i}/px4/{topic}"  # JSON, ULog-like
