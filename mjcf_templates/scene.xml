<!-- Static scene for the arms generator: options, defaults, lights, camera, floor.
     Arms are added in code with mujoco.MjSpec (arms/build.py); none is written here. -->
<mujoco model="arms_scene">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.02" gravity="0 0 0" integrator="implicitfast">
    <flag contact="disable"/>
  </option>
  <visual>
    <global offwidth="640" offheight="640"/>
    <quality shadowsize="0"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
  </visual>
  <default>
    <geom contype="0" conaffinity="0" density="500" rgba="0.55 0.6 0.68 1"/>
    <site size="0.012" rgba="0.9 0.3 0.2 1"/>
    <joint damping="0.1" armature="0.001"/>
  </default>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.93 0.93 0.93" rgb2="0.86 0.86 0.86"
             width="256" height="256" mark="edge" markrgb="0.8 0.8 0.8"/>
    <material name="grid" texture="grid" texrepeat="40 40" reflectance="0"/>
  </asset>
  <worldbody>
    <light name="top" pos="0 0 6" dir="0 0 -1" directional="true" diffuse="0.5 0.5 0.5"/>
    <camera name="top" pos="0 0 6" xyaxes="1 0 0 0 1 0" fovy="45"/>
    <geom name="floor" type="plane" size="10 10 0.1" pos="0 0 -0.05" material="grid"/>
  </worldbody>
</mujoco>
