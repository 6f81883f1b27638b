"""Vehicle assets: the MJCF in `assets/<name>/<name>.xml` and what the plant code reads from it.

The MJCF is the single source of truth. Mass, inertia and rotor sites are MuJoCo's; the values MuJoCo
cannot express natively (rotor lag, thrust constant, command mapping, rotor drag) are `<numeric>`
custom fields in the same file, read here by name.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path

import mujoco
import numpy as np

from cacda_bench.errors import UserInputError
from cacda_bench.paths import assets_dir

N_ROTORS = 4


@dataclass(frozen=True)
class RotorPlant:
    """Rotor and motor model of one vehicle (Gazebo-classic `gazebo_motor_model` semantics)."""

    motor_constant: float  # N/(rad/s)^2, thrust = k_f w^2
    moment_constant: float  # N m / N, drag torque per thrust
    time_constant_up: float  # s
    time_constant_down: float  # s
    max_rot_velocity: float  # rad/s
    input_scaling: float  # rad/s per unit command u
    zero_position_armed: float  # rad/s at u = 0 while armed
    rotor_drag_coefficient: float  # N per (rad/s)(m/s)
    rolling_moment_coefficient: float  # N m per (rad/s)(m/s)
    axial_velocity_zero_thrust: float  # m/s, thrust scales by clamp(1 - v_axial/this, 0, 1)
    rotor_direction: tuple[float, ...]  # +1 CCW, -1 CW, seen from above
    rotor_positions: np.ndarray  # (4, 3) m, FLU, relative to the base body's centre of mass

    def omega_ref(self, u: float) -> float:
        """Rotor speed reference (rad/s) for an armed motor command u in [0, 1]."""
        return min(self.input_scaling * u + self.zero_position_armed, self.max_rot_velocity)

    def u_for_thrust(self, thrust_per_rotor: float) -> float:
        """Command u whose steady rotor speed gives this thrust (N) at zero airspeed."""
        w = float(np.sqrt(thrust_per_rotor / self.motor_constant))
        return (w - self.zero_position_armed) / self.input_scaling


@dataclass(frozen=True)
class VehicleAsset:
    """A vehicle MJCF and the plant parameters read from it."""

    name: str
    xml_path: Path
    airframe_params: Path
    mass: float  # kg, whole vehicle (MuJoCo's subtree mass)
    inertia: np.ndarray  # (3,) kg m^2, base body principal inertia
    plant: RotorPlant

    def spec(self) -> mujoco.MjSpec:
        """A fresh MjSpec of the vehicle alone."""
        return mujoco.MjSpec.from_file(str(self.xml_path))

    def hover_command(self, gravity: float) -> float:
        """u at which four rotors carry the vehicle's weight."""
        return self.plant.u_for_thrust(self.mass * gravity / N_ROTORS)


def available_vehicles() -> list[str]:
    root = assets_dir()
    return sorted(p.name for p in root.iterdir()
                  if (p / f"{p.name}.xml").is_file() and (p / "airframe.params").is_file())


@cache
def load_vehicle(name: str) -> VehicleAsset:
    """Load `assets/<name>/<name>.xml`; an unknown name lists the known ones."""
    path = assets_dir() / name / f"{name}.xml"
    if not path.is_file():
        raise UserInputError(f"unknown vehicle {name!r}; available: {', '.join(available_vehicles())}")
    model = mujoco.MjModel.from_xml_path(str(path))

    def num(key: str) -> np.ndarray:
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, key)
        if i < 0:
            raise UserInputError(f"{path}: missing <numeric name={key!r}>")
        a, s = model.numeric_adr[i], model.numeric_size[i]
        return np.array(model.numeric_data[a:a + s])

    base = model.body("base_link")
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    pos = []
    for i in range(N_ROTORS):
        site = model.site(f"rotor{i}")
        # site position in the base frame, relative to the base body's own CoM (where
        # xfrc_applied acts)
        p_world = data.site_xpos[site.id] - data.xpos[base.id]
        pos.append(p_world - model.body_ipos[base.id])
    direction = tuple(float(d) for d in num("rotor_direction"))
    km = float(num("moment_constant")[0])
    for i in range(N_ROTORS):
        gear = model.actuator(f"motor{i}").gear
        if not np.isclose(gear[5], -direction[i] * km) or not np.isclose(gear[2], 1.0):
            raise UserInputError(f"{path}: motor{i} gear {gear} disagrees with rotor_direction and "
                                 "moment_constant (expected 0 0 1 0 0 -dir*km)")
    plant = RotorPlant(
        motor_constant=float(num("motor_constant")[0]),
        moment_constant=km,
        time_constant_up=float(num("time_constant_up")[0]),
        time_constant_down=float(num("time_constant_down")[0]),
        max_rot_velocity=float(num("max_rot_velocity")[0]),
        input_scaling=float(num("input_scaling")[0]),
        zero_position_armed=float(num("zero_position_armed")[0]),
        rotor_drag_coefficient=float(num("rotor_drag_coefficient")[0]),
        rolling_moment_coefficient=float(num("rolling_moment_coefficient")[0]),
        axial_velocity_zero_thrust=float(num("axial_velocity_zero_thrust")[0]),
        rotor_direction=direction,
        rotor_positions=np.array(pos),
    )
    return VehicleAsset(
        name=name,
        xml_path=path,
        airframe_params=path.parent / "airframe.params",
        mass=float(model.body_subtreemass[base.id]),
        inertia=np.array(model.body_inertia[base.id]),
        plant=plant,
    )
