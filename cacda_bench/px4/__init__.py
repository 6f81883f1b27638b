"""The emulated PX4 multicopter autopilot (v1.14 behaviour), split as PX4 splits its modules.

- `params`: parameters with PX4's names, defaults and QGroundControl `.params` files;
- `position_control`: mc_pos_control's PositionControl and ControlMath;
- `attitude_control`: mc_att_control's quaternion attitude law;
- `rate_control`: mc_rate_control's K-PID with anti-windup;
- `allocation`: control_allocator's normalized pseudo-inverse and sequential desaturation;
- `hover_thrust`: mc_hover_thrust_estimator's zero-order EKF;
- `offboard`: mavlink_receiver's SET_POSITION_TARGET_LOCAL_NED handling and COM_OF_LOSS_T;
- `cascade`: the multi-rate composition of all of the above over many vehicles;
- `commander`: commander's arming and navigation states, mc_pos_control's takeoff state machine and
  the land detector, driving the simulator's vehicles through the `Vehicles` protocol;
- `layout`: the flat state array's blocks and their named views (`StateView`).

Frames: everything here is NED (world) and FRD (body), as in PX4. The conversion from the
simulator's ENU/FLU lives in `frames` and nowhere else.
"""

PX4_VERSION = "v1.14"
"""The PX4 release whose behaviour and defaults are emulated (MC_ROLL_P = 6.5, no yaw torque LPF)."""
