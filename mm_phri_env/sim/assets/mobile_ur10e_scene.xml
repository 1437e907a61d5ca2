<!-- The mobile UR10e on a floor, lit, with an oblique view of the robot and the workspace in front of
     it (+x) and a top-down view of +-3 m around the start position. -->
<mujoco model="mobile_ur10e scene">
  <include file="mobile_ur10e.xml"/>

  <statistic center="0.8 0 0.7" extent="3"/>

  <visual>
    <headlight diffuse="0.35 0.35 0.35" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="4096"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.85 0.88 0.92" rgb2="1 1 1"
      width="512" height="512"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 8" dir="0 0 -1" directional="true" diffuse="0.4 0.4 0.4"
      castshadow="true"/>
    <geom name="floor" type="plane" size="12 12 0.05" material="floor"/>
    <!-- Front-right three-quarter view aimed at (1.0, 0, 0.55): the robot and about 2 m ahead of it. -->
    <camera name="perspective" pos="3.0 -2.6 2.2" xyaxes="0.7926 0.6097 0 -0.2740 0.3562 0.8933"
      fovy="50"/>
    <!-- Straight down; at 4:3 it frames x in [-4.4, 4.4], y in [-3.3, 3.3] (image up = world +y). -->
    <camera name="top" pos="0 0 8" fovy="45" mode="fixed"/>
  </worldbody>
</mujoco>
