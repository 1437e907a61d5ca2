<!-- The planar robot on a floor, lit, with a top-down camera over the paper's workspace. -->
<mujoco model="planar_2p3r scene">
  <include file="planar_2p3r.xml"/>

  <statistic center="-1 1.75 0" extent="5"/>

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
    <light name="sun" pos="-1 1.75 8" dir="0 0 -1" directional="true" diffuse="0.35 0.35 0.35"
      castshadow="true"/>
    <geom name="floor" type="plane" size="12 12 0.05" material="floor"/>
    <!-- Straight down; at 4:3 it frames x in [-5.4, 3.4], y in [-1.6, 5.1] (image up = world +y). -->
    <camera name="top" pos="-1 1.75 8" fovy="45" mode="fixed"/>
    <!-- An oblique view of the workspace from the south-east. -->
    <camera name="perspective" pos="2 -3 4" xyaxes="0.852 0.524 0 -0.287 0.467 0.836" fovy="55"/>
  </worldbody>
</mujoco>
