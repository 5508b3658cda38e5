<!--
  The shared scene: simulation options, the task frame and the camera. Task frame = world frame:
  origin at the centre of the nominal hole's top face, z up; the peg is inserted along -z.
  Site "ref" is the task-frame origin, the reference site of the impedance actuators.
-->
<mujoco model="scene">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.003125" integrator="implicitfast" cone="elliptic" gravity="0 0 -9.81"/>
  <size memory="4M"/>

  <visual>
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="2048"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1=".82 .84 .86" rgb2=".72 .74 .76"
             width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0.05"/>
    <material name="fixture" rgba="0.35 0.38 0.42 1"/>
    <material name="peg" rgba="0.85 0.55 0.15 1"/>
  </asset>

  <default>
    <geom solref="0.01 1" solimp="0.95 0.99 0.001" friction="0.4 0.005 0.0001" condim="3"/>
  </default>

  <worldbody>
    <light pos="0.3 -0.3 0.6" dir="-0.5 0.5 -1" diffuse="0.8 0.8 0.8"/>
    <geom name="floor" type="plane" size="0.6 0.6 0.01" pos="0 0 -0.06" material="floor"
          contype="0" conaffinity="0"/>
    <site name="ref" pos="0 0 0" size="0.002" rgba="0 0.6 1 0.5"/>
    <camera name="side" pos="0.16 -0.16 0.06" xyaxes="0.707 0.707 0 -0.15 0.15 0.977"/>
  </worldbody>
</mujoco>
