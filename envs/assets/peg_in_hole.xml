<!--
  Peg-in-hole under Cartesian impedance control.

  Task frame = world frame: origin at the centre of the nominal hole's top face, z up; the peg is
  inserted along -z. The hole body is moved per episode (the hole pose error that the reference,
  planned on the nominal hole, does not know about); the wall geoms are moved per episode to set
  the clearance.

  Impedance: the three `general` actuators with site transmission (site tcp, refsite ref) act along
  unit directions written into actuator_gear[:, :3] (the principal axes of K) with
  gainprm[0] = lambda_i, biasprm = (0, -lambda_i, -c_i) and ctrl = v_i . x_ref, so MuJoCo evaluates
  f_i = lambda_i (v_i . x_ref - v_i . x) - c_i v_i . xdot at every physics step: exactly
  K (x_ref - x) - D xdot with D sharing K's eigenvectors. gravcomp cancels gravity.
  Rotational impedance is fixed (the hinge springs): the human model is translational.

  Names used by the code: bodies hole, handle, peg; geoms peg, wall_px, wall_nx, wall_py, wall_ny,
  bottom; sites tcp, ref, ft; sensors ft_force, ft_torque; joints x, y, z, rx, ry, rz.
-->
<mujoco model="peg_in_hole">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" gravity="0 0 -9.81"/>
  <size memory="2M"/>

  <visual>
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="2048"/>
  </visual>

  <asset>
    <!-- A wall whose inner face is the plane x = 0 (local frame), cut by a 45-degree chamfer of
         3 mm at the top edge: cross-section (x, z) = (0,-0.035) (0,-0.003) (0.003,0) (0.03,0)
         (0.03,-0.035), extruded over y in [-0.05, 0.05]. Convex, so collisions are exact. -->
    <mesh name="chamfered_wall"
          vertex="0 -0.05 -0.035  0 -0.05 -0.003  0.003 -0.05 0  0.03 -0.05 0  0.03 -0.05 -0.035
                  0  0.05 -0.035  0  0.05 -0.003  0.003  0.05 0  0.03  0.05 0  0.03  0.05 -0.035"/>
    <texture name="grid" type="2d" builtin="checker" rgb1=".82 .84 .86" rgb2=".72 .74 .76"
             width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0.05"/>
    <material name="fixture" rgba="0.35 0.38 0.42 1"/>
    <material name="peg" rgba="0.85 0.55 0.15 1"/>
  </asset>

  <default>
    <geom solref="0.005 1" solimp="0.95 0.99 0.001" friction="0.4 0.005 0.0001" condim="3"/>
    <default class="seal">
      <geom type="capsule" size="0.001" solref="0.02 1" solimp="0.0 0.95 0.002" rgba="0.1 0.1 0.1 1"/>
    </default>
    <default class="wall">
      <geom type="mesh" mesh="chamfered_wall" material="fixture"/>
    </default>
  </default>

  <worldbody>
    <light pos="0.3 -0.3 0.6" dir="-0.5 0.5 -1" diffuse="0.8 0.8 0.8"/>
    <geom name="floor" type="plane" size="0.3 0.3 0.01" pos="0 0 -0.045" material="floor"
          contype="0" conaffinity="0"/>
    <site name="ref" pos="0 0 0" size="0.002" rgba="0 0.6 1 0.5"/>
    <camera name="side" pos="0.16 -0.16 0.06" xyaxes="0.707 0.707 0 -0.15 0.15 0.977"/>

    <body name="hole" pos="0 0 0">
      <geom name="wall_px" class="wall" pos="0.0105 0 0"/>
      <geom name="wall_nx" class="wall" pos="-0.0105 0 0" euler="0 0 3.14159265358979"/>
      <geom name="wall_py" class="wall" pos="0 0.0105 0" euler="0 0 1.5707963267949"/>
      <geom name="wall_ny" class="wall" pos="0 -0.0105 0" euler="0 0 -1.5707963267949"/>
      <!-- A square "O-ring" 10 mm down: four capsules of 1 mm radius whose surfaces reach past the
           peg's faces by the seal interference (set per episode). Their soft contact squeezes
           the peg, so the insertion needs an axial push against the friction. -->
      <geom name="seal_px" class="seal" fromto="0.0107 -0.0095 -0.01 0.0107 0.0095 -0.01"/>
      <geom name="seal_nx" class="seal" fromto="-0.0107 -0.0095 -0.01 -0.0107 0.0095 -0.01"/>
      <geom name="seal_py" class="seal" fromto="-0.0095 0.0107 -0.01 0.0095 0.0107 -0.01"/>
      <geom name="seal_ny" class="seal" fromto="-0.0095 -0.0107 -0.01 0.0095 -0.0107 -0.01"/>
      <geom name="bottom" type="box" size="0.04 0.04 0.005" pos="0 0 -0.04" material="fixture"/>
    </body>

    <!-- The handle is the robot's effective mass at the tool centre point (tcp = peg tip). -->
    <body name="handle" pos="0 0 0.03" gravcomp="1">
      <joint name="x" type="slide" axis="1 0 0" frictionloss="2.0"/>
      <joint name="y" type="slide" axis="0 1 0" frictionloss="2.0"/>
      <joint name="z" type="slide" axis="0 0 1" frictionloss="2.0"/>
      <joint name="rx" type="hinge" axis="1 0 0" stiffness="4" damping="0.15" pos="0 0 0.06"/>
      <joint name="ry" type="hinge" axis="0 1 0" stiffness="4" damping="0.15" pos="0 0 0.06"/>
      <joint name="rz" type="hinge" axis="0 0 1" stiffness="4" damping="0.15" pos="0 0 0.06"/>
      <inertial pos="0 0 0.06" mass="1.0" diaginertia="0.002 0.002 0.002"/>
      <site name="tcp" pos="0 0 0" size="0.002" rgba="1 0 0 1"/>
      <body name="peg" pos="0 0 0" gravcomp="1">
        <geom name="peg" type="box" size="0.01 0.01 0.03" pos="0 0 0.03" mass="0.2" material="peg"/>
        <site name="ft" pos="0 0 0.06" size="0.003"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="k1" site="tcp" refsite="ref" gear="1 0 0 0 0 0" gaintype="fixed"
             biastype="affine" gainprm="500" biasprm="0 -500 -50"/>
    <general name="k2" site="tcp" refsite="ref" gear="0 1 0 0 0 0" gaintype="fixed"
             biastype="affine" gainprm="500" biasprm="0 -500 -50"/>
    <general name="k3" site="tcp" refsite="ref" gear="0 0 1 0 0 0" gaintype="fixed"
             biastype="affine" gainprm="500" biasprm="0 -500 -50"/>
  </actuator>

  <sensor>
    <force name="ft_force" site="ft"/>
    <torque name="ft_torque" site="ft"/>
  </sensor>
</mujoco>
