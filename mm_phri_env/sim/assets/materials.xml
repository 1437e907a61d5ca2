<!-- Materials shared by the planar robot and its scene. -->
<mujoco>
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="512" height="512" mark="edge"
      rgb1="0.92 0.92 0.9" rgb2="0.92 0.92 0.9" markrgb="0.7 0.72 0.75"/>
    <material name="floor" texture="grid" texrepeat="2 2" texuniform="true" specular="0" shininess="0"/>
    <material name="platform" rgba="0.38 0.4 0.44 1"/>
    <material name="platform_trim" rgba="0.2 0.21 0.24 1"/>
    <material name="link" rgba="0.08 0.2 0.55 1"/>
    <material name="last_link" rgba="0.8 0.15 0.12 1"/>
    <material name="joint" rgba="0.12 0.12 0.14 1"/>
    <material name="marker" rgba="1 1 1 1"/>
  </asset>
</mujoco>
