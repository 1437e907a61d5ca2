<!--
  The paper's planar mobile manipulator (Table 2): a holonomic platform as two slides (world +y, then
  world +x) carrying a three-link arm (1.0, 1.3, 0.7 m) with hinges about +z.

  The kinematics equal mm_phri_env.kinematics.planar_2p3r(): every body frame lies in the plane z = 0,
  at q = 0 the straight arm points along world +y and ee_site sits at (0, 3, 0) with its x axis along
  the last link, so the heading is phi = atan2(R[1, 0], R[0, 0]). The geoms are drawn a little above
  the plane (z = 0 to 0.22) so that they sit on the floor.

  Nothing in the robot makes contacts: the visual geoms are in group 2, the collision proxies in group
  3 with contype = conaffinity = 0 (they serve distance queries such as mj_geomDistance). The joints
  have no limits; the position limits of planar_2p3r() are the controller's business. Gravity acts
  along -z and does no work on joints that all move in the x-y plane.
  Collision detection is switched off (flag contact="disable"): with no geom able to collide it
  would find nothing, and its broad phase costs about a tenth of each physics step.

  Velocity servos drive every joint. The implicitfast integrator treats their damping (kv) implicitly,
  so the stiff gains stay stable at large timesteps (tests run 0.002 s and 0.005 s).
-->
<mujoco model="planar_2p3r">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.002" integrator="implicitfast">
    <flag contact="disable"/>
  </option>

  <default>
    <default class="planar_2p3r">
      <joint damping="0.01"/>
      <site group="4" rgba="1 0.6 0 1" size="0.02"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2"/>
        <default class="link">
          <geom type="capsule" size="0.06" material="link"/>
        </default>
        <default class="joint_cap">
          <geom type="cylinder" size="0.085 0.03" material="joint"/>
        </default>
      </default>
      <default class="collision">
        <geom contype="0" conaffinity="0" group="3"/>
      </default>
      <!-- Gains sized to what each joint moves: about 50 kg on the slides and up to 10.6 kg m^2 on
           arm_r1 (straight arm), so kv / inertia >= 1900 1/s, a tracking time constant under 0.6 ms. -->
      <default class="platform_servo">
        <velocity kv="1e5" ctrlrange="-5 5"/>
      </default>
      <default class="arm_servo">
        <velocity kv="2e4" ctrlrange="-10 10"/>
      </default>
    </default>
  </default>

  <include file="materials.xml"/>

  <worldbody>
    <body name="carriage" childclass="planar_2p3r">
      <!-- The y slide's carriage: a rail runner with no geometry of its own. -->
      <inertial pos="0 0 0.07" mass="5" diaginertia="0.1 0.1 0.1"/>
      <joint name="platform_y" type="slide" axis="0 1 0"/>
      <body name="platform">
        <inertial pos="0 0 0.07" mass="40" diaginertia="0.9 0.9 1.7"/>
        <joint name="platform_x" type="slide" axis="1 0 0"/>
        <geom name="platform_body" class="visual" type="box" size="0.25 0.25 0.06" pos="0 0 0.07"
          material="platform"/>
        <geom name="platform_bumper" class="visual" type="box" size="0.27 0.27 0.015" pos="0 0 0.03"
          material="platform_trim"/>
        <geom name="base_marker" class="visual" type="cylinder" size="0.12 0.004" pos="0 0 0.134"
          material="marker"/>
        <geom name="platform_collision" class="collision" type="box" size="0.27 0.27 0.065"
          pos="0 0 0.065"/>
        <site name="base_site"/>
        <!-- The arm's zero direction is world +y: the link frames' x axes run along the links. -->
        <body name="link1" xyaxes="0 1 0 -1 0 0">
          <inertial pos="0.5 0 0.16" mass="2" diaginertia="0.002 0.17 0.17"/>
          <joint name="arm_r1" axis="0 0 1"/>
          <geom name="joint1_cap" class="joint_cap" pos="0 0 0.16"/>
          <geom name="link1_visual" class="link" fromto="0 0 0.16 1 0 0.16"/>
          <geom name="link1_collision" class="collision" type="capsule" size="0.06"
            fromto="0 0 0.16 1 0 0.16"/>
          <body name="link2" pos="1 0 0">
            <inertial pos="0.65 0 0.16" mass="1.5" diaginertia="0.0015 0.21 0.21"/>
            <joint name="arm_r2" axis="0 0 1"/>
            <geom name="joint2_cap" class="joint_cap" pos="0 0 0.16"/>
            <geom name="link2_visual" class="link" fromto="0 0 0.16 1.3 0 0.16"/>
            <geom name="link2_collision" class="collision" type="capsule" size="0.06"
              fromto="0 0 0.16 1.3 0 0.16"/>
            <body name="link3" pos="1.3 0 0">
              <inertial pos="0.35 0 0.16" mass="0.8" diaginertia="0.0008 0.033 0.033"/>
              <joint name="arm_r3" axis="0 0 1"/>
              <geom name="joint3_cap" class="joint_cap" pos="0 0 0.16"/>
              <geom name="link3_visual" class="link" fromto="0 0 0.16 0.7 0 0.16" material="last_link"/>
              <geom name="link3_collision" class="collision" type="capsule" size="0.06"
                fromto="0 0 0.16 0.7 0 0.16"/>
              <site name="ee_site" pos="0.7 0 0"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <velocity name="act_platform_y" class="platform_servo" joint="platform_y"/>
    <velocity name="act_platform_x" class="platform_servo" joint="platform_x"/>
    <velocity name="act_arm_r1" class="arm_servo" joint="arm_r1"/>
    <velocity name="act_arm_r2" class="arm_servo" joint="arm_r2"/>
    <velocity name="act_arm_r3" class="arm_servo" joint="arm_r3"/>
  </actuator>

  <keyframe>
    <!-- The paper's default start: platform at the origin, arm elbow up with the end effector on the
         first path point (1, 1.5) at heading pi/2 (planar_arm_ik); q = 0 would be a singular pose. -->
    <key name="home" qpos="0 0 0.29474933 -1.98651353 1.69176421" ctrl="0 0 0 0 0"/>
  </keyframe>
</mujoco>
