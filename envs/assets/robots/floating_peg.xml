<!--
  Robot "floating peg": the robot's effective mass at the tool centre point as a handle on three
  slide joints (Coulomb joint friction set per episode), a wrist of three sprung hinges (the fixed
  rotational impedance) and the peg, a 20 x 20 x 60 mm box whose tip is the tool centre point.
  The peg's bottom edges are rounded (1.5 mm: four capsules, which collide only with the part's top
  faces and rounded entry, contype 4), as real pegs are chamfered: with square edges a peg landing
  on the hole's rounded entry near its apex was pushed up and out over it instead of sliding in,
  and the cable dragged it across the top face while the push built up to the force limit (most
  of the expert replay's force failures on the calibration episodes).

  Contract with the tasks and the controller (names the code looks up):
  bodies handle, peg; site tcp (peg tip), site ft (wrist force/torque sensor); joints x y z
  (translation), rx ry rz (wrist); actuators k1 k2 k3: the Cartesian impedance. They are
  `general` actuators with site transmission (site tcp, refsite ref) whose gear, gain and affine
  bias the controller rewrites every control step, so MuJoCo evaluates
  f_i = lambda_i (v_i . x_ref - v_i . x) - c_i v_i . xdot along each principal axis v_i.
  gravcomp cancels gravity.
-->
<mujoco model="floating_peg">
  <worldbody>
    <body name="handle" pos="0 0 0.045" gravcomp="1">
      <joint name="x" type="slide" axis="1 0 0" frictionloss="1.5"/>
      <joint name="y" type="slide" axis="0 1 0" frictionloss="1.5"/>
      <joint name="z" type="slide" axis="0 0 1" frictionloss="1.5"/>
      <joint name="rx" type="hinge" axis="1 0 0" stiffness="100" damping="1.0" pos="0 0 0.06"/>
      <joint name="ry" type="hinge" axis="0 1 0" stiffness="100" damping="1.0" pos="0 0 0.06"/>
      <joint name="rz" type="hinge" axis="0 0 1" stiffness="100" damping="1.0" pos="0 0 0.06"/>
      <inertial pos="0 0 0.06" mass="1.0" diaginertia="0.002 0.002 0.002"/>
      <site name="tcp" pos="0 0 0" size="0.002" rgba="1 0 0 1"/>
      <body name="peg" pos="0 0 0" gravcomp="1">
        <geom name="peg" type="box" size="0.01 0.01 0.02925" pos="0 0 0.03075" mass="0.2" material="peg"/>
        <geom type="capsule" size="0.0015" fromto="0.0085 -0.0085 0.0015 0.0085 0.0085 0.0015" mass="0.001" material="peg"
              contype="4" conaffinity="0"/>
        <geom type="capsule" size="0.0015" fromto="-0.0085 -0.0085 0.0015 -0.0085 0.0085 0.0015" mass="0.001" material="peg"
              contype="4" conaffinity="0"/>
        <geom type="capsule" size="0.0015" fromto="-0.0085 0.0085 0.0015 0.0085 0.0085 0.0015" mass="0.001" material="peg"
              contype="4" conaffinity="0"/>
        <geom type="capsule" size="0.0015" fromto="-0.0085 -0.0085 0.0015 0.0085 -0.0085 0.0015" mass="0.001" material="peg"
              contype="4" conaffinity="0"/>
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
