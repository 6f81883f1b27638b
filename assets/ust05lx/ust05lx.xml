<!--
  Hokuyo UST-05LX 2-D LiDAR as MuJoCo rangefinders: 1025 beams over 270 deg (the paper's raw
  frame), beam k at -135 deg + k * 270/1024 deg in the sensor frame (x forward, z up). Each
  rangefinder ray runs along its site's +z axis, so each site's z axis is laid horizontally.
  Attach this body to a vehicle mount; the ray origin is the body origin. README.md has the
  parameters and sources. One rangefinder per beam site, named range_NNNN, is added when the
  world is built (cacda_bench.model.builder.lidar_spec): MuJoCo 4's replicate of 1025 sensors
  takes seconds to parse, adding them through MjSpec takes milliseconds.
-->
<mujoco model="ust05lx">
  <worldbody>
    <body name="lidar">
      <geom name="lidar_case" type="box" size="0.025 0.025 0.035" contype="0" conaffinity="0"
            group="1" density="0" rgba="0.1 0.1 0.1 1"/>
      <frame euler="0 0 -135">
        <replicate count="1025" euler="0 0 0.263671875" sep="_">
          <site name="beam" zaxis="1 0 0" size="0.001" group="5"/>
        </replicate>
      </frame>
    </body>
  </worldbody>
</mujoco>
