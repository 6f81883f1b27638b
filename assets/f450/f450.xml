<!--
  The paper's real platform: DJI F450 frame, T-Motor Air Gear 450 power set (AIR2216 KV880,
  T9545 props) on 4S, Pixhawk 4, Jetson Xavier NX, Hokuyo UST-05LX. Body frame FLU.
  Datasheet values where they exist, stated estimates where not: README.md says which is which.
-->
<mujoco model="f450">
  <!-- one body per vehicle: rotors and payload weld into base_link, so sensors exclude it -->
  <compiler fusestatic="true"/>
  <custom>
    <numeric name="motor_constant" data="8.25e-06"/>
    <numeric name="moment_constant" data="0.016"/>
    <numeric name="time_constant_up" data="0.0125"/>
    <numeric name="time_constant_down" data="0.025"/>
    <numeric name="max_rot_velocity" data="1090"/>
    <numeric name="input_scaling" data="940"/>
    <numeric name="zero_position_armed" data="150"/>
    <numeric name="rotor_drag_coefficient" data="8.06428e-05"/>
    <numeric name="rolling_moment_coefficient" data="1e-06"/>
    <numeric name="axial_velocity_zero_thrust" data="25"/>
    <numeric name="rotor_direction" data="1 1 -1 -1"/>
  </custom>

  <default>
    <default class="f450">
      <default class="visual">
        <geom contype="0" conaffinity="0" group="1" density="0"/>
      </default>
      <default class="collision">
        <geom group="3" density="0" rgba="0.5 0.5 0.5 0.3"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base_link" childclass="f450">
      <freejoint name="root"/>
      <!-- frame + electronics + battery, lumped: mass and inertia are estimates (README) -->
      <inertial pos="0 0 0" mass="1.52" diaginertia="0.0105 0.0105 0.0118"/>
      <geom name="hull" class="collision" type="box" size="0.2 0.2 0.09"/>
      <geom name="plate" class="visual" type="cylinder" size="0.07 0.01" rgba="0.9 0.9 0.9 1"/>
      <geom name="battery" class="visual" type="box" size="0.07 0.022 0.017" pos="0 0 -0.03" rgba="0.2 0.2 0.2 1"/>
      <geom name="xavier" class="visual" type="box" size="0.05 0.045 0.015" pos="0 0 0.03" rgba="0.1 0.5 0.1 1"/>
      <geom name="arm_front_right" class="visual" type="capsule" fromto="0 0 0 0.159 -0.159 0" size="0.015" rgba="0.9 0.1 0.1 1"/>
      <geom name="arm_rear_left" class="visual" type="capsule" fromto="0 0 0 -0.159 0.159 0" size="0.015" rgba="0.9 0.9 0.9 1"/>
      <geom name="arm_front_left" class="visual" type="capsule" fromto="0 0 0 0.159 0.159 0" size="0.015" rgba="0.9 0.1 0.1 1"/>
      <geom name="arm_rear_right" class="visual" type="capsule" fromto="0 0 0 -0.159 -0.159 0" size="0.015" rgba="0.9 0.9 0.9 1"/>
      <site name="imu" pos="0 0 0" size="0.01"/>
      <site name="lidar_mount" pos="0 0 0.07" size="0.01"/>
      <body name="lidar_mass" pos="0 0 0.07">
        <!-- Hokuyo UST-05LX: 130 g, 50 x 50 x 70 mm (datasheet) -->
        <inertial pos="0 0 0" mass="0.13" diaginertia="8.0e-05 8.0e-05 5.4e-05"/>
        <geom class="visual" type="box" size="0.025 0.025 0.035" rgba="0.1 0.1 0.1 1"/>
      </body>
      <body name="rotor_0" pos="0.159 -0.159 0.03">
        <!-- AIR2216 motor 0.071 kg + T9545 prop 0.011 kg (T-Motor datasheet) -->
        <inertial pos="0 0 0" mass="0.082" diaginertia="1.5e-05 4.0e-05 4.0e-05"/>
        <geom name="prop0" class="collision" type="cylinder" size="0.121 0.0025"/>
        <geom class="visual" type="cylinder" size="0.121 0.002" rgba="0.1 0.1 0.1 0.4"/>
        <site name="rotor0" pos="0 0 0" size="0.01"/>
      </body>
      <body name="rotor_1" pos="-0.159 0.159 0.03">
        <inertial pos="0 0 0" mass="0.082" diaginertia="1.5e-05 4.0e-05 4.0e-05"/>
        <geom name="prop1" class="collision" type="cylinder" size="0.121 0.0025"/>
        <geom class="visual" type="cylinder" size="0.121 0.002" rgba="0.1 0.1 0.1 0.4"/>
        <site name="rotor1" pos="0 0 0" size="0.01"/>
      </body>
      <body name="rotor_2" pos="0.159 0.159 0.03">
        <inertial pos="0 0 0" mass="0.082" diaginertia="1.5e-05 4.0e-05 4.0e-05"/>
        <geom name="prop2" class="collision" type="cylinder" size="0.121 0.0025"/>
        <geom class="visual" type="cylinder" size="0.121 0.002" rgba="0.1 0.1 0.1 0.4"/>
        <site name="rotor2" pos="0 0 0" size="0.01"/>
      </body>
      <body name="rotor_3" pos="-0.159 -0.159 0.03">
        <inertial pos="0 0 0" mass="0.082" diaginertia="1.5e-05 4.0e-05 4.0e-05"/>
        <geom name="prop3" class="collision" type="cylinder" size="0.121 0.0025"/>
        <geom class="visual" type="cylinder" size="0.121 0.002" rgba="0.1 0.1 0.1 0.4"/>
        <site name="rotor3" pos="0 0 0" size="0.01"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="motor0" site="rotor0" gear="0 0 1 0 0 -0.016"/>
    <general name="motor1" site="rotor1" gear="0 0 1 0 0 -0.016"/>
    <general name="motor2" site="rotor2" gear="0 0 1 0 0 0.016"/>
    <general name="motor3" site="rotor3" gear="0 0 1 0 0 0.016"/>
  </actuator>
</mujoco>
