<!--
  PX4 Gazebo-classic iris SITL plant (PX4/PX4-SITL_gazebo-classic models/iris/iris.sdf.jinja).
  Body frame FLU (x forward, y left, z up). Every value's unit and source: README.md.
  What MuJoCo cannot express (rotor lag with separate up/down time constants, thrust k_f w^2,
  rotor drag, the command mapping) is plant code (cacda_bench/plant) reading the numerics below.
-->
<mujoco model="iris">
  <!-- one body per vehicle: rotors and payload weld into base_link, so sensors exclude it -->
  <compiler fusestatic="true"/>
  <custom>
    <numeric name="motor_constant" data="5.84e-06"/>
    <numeric name="moment_constant" data="0.06"/>
    <numeric name="time_constant_up" data="0.0125"/>
    <numeric name="time_constant_down" data="0.025"/>
    <numeric name="max_rot_velocity" data="1100"/>
    <numeric name="input_scaling" data="1000"/>
    <numeric name="zero_position_armed" data="100"/>
    <numeric name="rotor_drag_coefficient" data="0.000175"/>
    <numeric name="rolling_moment_coefficient" data="1e-06"/>
    <numeric name="axial_velocity_zero_thrust" data="25"/>
    <numeric name="rotor_direction" data="1 1 -1 -1"/>
  </custom>

  <default>
    <default class="iris">
      <default class="visual">
        <geom contype="0" conaffinity="0" group="1" density="0"/>
      </default>
      <default class="collision">
        <geom group="3" density="0" rgba="0.5 0.5 0.5 0.3"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base_link" childclass="iris">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="1.5" diaginertia="0.029125 0.029125 0.055225"/>
      <geom name="hull" class="collision" type="box" size="0.235 0.235 0.055"/>
      <geom name="body_visual" class="visual" type="box" size="0.09 0.06 0.035" rgba="0.2 0.2 0.2 1"/>
      <geom name="arm_front_right" class="visual" type="capsule" fromto="0 0 0 0.13 -0.22 0.015" size="0.012" rgba="0.25 0.25 0.25 1"/>
      <geom name="arm_rear_left" class="visual" type="capsule" fromto="0 0 0 -0.13 0.2 0.015" size="0.012" rgba="0.25 0.25 0.25 1"/>
      <geom name="arm_front_left" class="visual" type="capsule" fromto="0 0 0 0.13 0.22 0.015" size="0.012" rgba="0.25 0.25 0.25 1"/>
      <geom name="arm_rear_right" class="visual" type="capsule" fromto="0 0 0 -0.13 -0.2 0.015" size="0.012" rgba="0.25 0.25 0.25 1"/>
      <site name="imu" pos="0 0 0" size="0.01"/>
      <site name="lidar_mount" pos="0 0 0.03" size="0.01"/>
      <body name="imu_link">
        <inertial pos="0 0 0" mass="0.015" diaginertia="1e-05 1e-05 1e-05"/>
      </body>
      <body name="gps0">
        <inertial pos="0 0 0" mass="0.01" diaginertia="2.1733e-06 2.1733e-06 1.8e-07"/>
      </body>
      <body name="rotor_0" pos="0.13 -0.22 0.023">
        <inertial pos="0 0 0" mass="0.005" diaginertia="9.75e-07 0.000273104 0.000274004"/>
        <geom name="prop0" class="collision" type="cylinder" size="0.128 0.0025"/>
        <geom class="visual" type="cylinder" size="0.128 0.002" rgba="0.1 0.3 0.9 0.4"/>
        <site name="rotor0" pos="0 0 0" size="0.01"/>
      </body>
      <body name="rotor_1" pos="-0.13 0.2 0.023">
        <inertial pos="0 0 0" mass="0.005" diaginertia="9.75e-07 0.000273104 0.000274004"/>
        <geom name="prop1" class="collision" type="cylinder" size="0.128 0.0025"/>
        <geom class="visual" type="cylinder" size="0.128 0.002" rgba="0.3 0.3 0.3 0.4"/>
        <site name="rotor1" pos="0 0 0" size="0.01"/>
      </body>
      <body name="rotor_2" pos="0.13 0.22 0.023">
        <inertial pos="0 0 0" mass="0.005" diaginertia="9.75e-07 0.000273104 0.000274004"/>
        <geom name="prop2" class="collision" type="cylinder" size="0.128 0.0025"/>
        <geom class="visual" type="cylinder" size="0.128 0.002" rgba="0.1 0.3 0.9 0.4"/>
        <site name="rotor2" pos="0 0 0" size="0.01"/>
      </body>
      <body name="rotor_3" pos="-0.13 -0.2 0.023">
        <inertial pos="0 0 0" mass="0.005" diaginertia="9.75e-07 0.000273104 0.000274004"/>
        <geom name="prop3" class="collision" type="cylinder" size="0.128 0.0025"/>
        <geom class="visual" type="cylinder" size="0.128 0.002" rgba="0.3 0.3 0.3 0.4"/>
        <site name="rotor3" pos="0 0 0" size="0.01"/>
      </body>
    </body>
  </worldbody>

  <!-- ctrl = rotor thrust (N) from the plant; gear[5] = -dir * moment_constant (drag torque). -->
  <actuator>
    <general name="motor0" site="rotor0" gear="0 0 1 0 0 -0.06"/>
    <general name="motor1" site="rotor1" gear="0 0 1 0 0 -0.06"/>
    <general name="motor2" site="rotor2" gear="0 0 1 0 0 0.06"/>
    <general name="motor3" site="rotor3" gear="0 0 1 0 0 0.06"/>
  </actuator>
</mujoco>
