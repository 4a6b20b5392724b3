<!--
  The arena: floor, lights and a camera that tracks the formation's centre of mass.

  ppfc_mj.scene attaches one quadrotor.xml per drone into this file, namespaced "drone{i}/".
  The floor collides on bit 0 (contype = conaffinity = 1); drones use bit 1 among themselves and
  bit 0 only when floor collisions are switched on.
-->
<mujoco model="ppfc_arena">
  <compiler angle="radian" autolimits="true"/>

  <option gravity="0 0 -9.8" timestep="0.001"/>
  <!-- Where the callback engine (ppfc_mj.sim.callback) finds the record of a run's world. -->
  <custom><numeric name="ppfc_world" size="2"/></custom>

  <visual>
    <quality shadowsize="0" offsamples="0"/>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="120" elevation="-20"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" width="512" height="512"
             rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3" mark="edge" markrgb="0.8 0.8 0.8"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true" reflectance="0"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 10" dir="0 0 -1" directional="true" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="1"/>
    <camera name="formation" mode="trackcom" pos="0 -6 4" xyaxes="1 0 0 0 0.55 0.835"/>
  </worldbody>
</mujoco>
