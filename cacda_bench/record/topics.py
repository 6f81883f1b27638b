"""Topic names and rates shared by the MCAP sink, the Rerun sink and the replay."""

from __future__ import annotations

TF = "/tf"  # foxglove.FrameTransforms: world -> uav{i}, world -> dynamic{k}, at the monitor rate
SCENE = "/scene"  # foxglove.SceneUpdate: obstacles and goals, once at the start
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
