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
    <!-- The mobile UR10e: arm shells and caps, the swerve-drive base and the hand-guiding tool. -->
    <material name="ur_shell" rgba="0.82 0.84 0.86 1" specular="0.3"/>
    <material name="ur_cap" rgba="0.3 0.5 0.72 1"/>
    <material name="ur_flange" rgba="0.55 0.57 0.6 1" specular="0.5"/>
    <material name="vogui_body" rgba="0.3 0.32 0.35 1"/>
    <material name="vogui_trim" rgba="0.95 0.5 0.1 1"/>
    <material name="module_fork" rgba="0.55 0.57 0.6 1"/>
    <material name="wheel_tyre" rgba="0.07 0.07 0.08 1" specular="0.1"/>
    <material name="wheel_hub" rgba="0.7 0.72 0.75 1"/>
    <material name="wheel_marker" rgba="1 0.78 0 1"/>
    <material name="tool_body" rgba="0.22 0.23 0.25 1"/>
    <material name="tool_grip" rgba="0.8 0.15 0.12 1"/>
  </asset>
</mujoco>
