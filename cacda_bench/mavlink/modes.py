"""PX4's flight modes as MAVLink carries them: custom_mode = main << 16 | sub << 24 (px4_custom_mode.h)."""

from __future__ import annotations

# PX4 custom_mode: main << 16 | sub << 24 (px4_custom_mode.h)
MAIN = {"MANUAL": 1, "ALTCTL": 2, "POSCTL": 3, "AUTO": 4, "OFFBOARD": 6}
AUTO_SUB = {"AUTO.TAKEOFF": 2, "AUTO.LOITER": 3, "AUTO.LAND": 6}

def custom_mode(nav: str) -> int:
    if nav.startswith("AUTO."):
        return (MAIN["AUTO"] << 16) | (AUTO_SUB[nav] << 24)
    return MAIN[nav] << 16


def nav_from_custom(main: int, sub: int) -> str | None:
    if main == MAIN["OFFBOARD"]:
        return "OFFBOARD"
    if main == MAIN["POSCTL"]:
        return "POSCTL"
    if main == MAIN["AUTO"]:
        return {v: k for k, v in AUTO_SUB.items()}.get(sub)
    return None
