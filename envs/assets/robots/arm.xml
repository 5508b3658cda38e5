<!--
  Robot "arm": a 7-DoF torque-controlled arm with the Franka Emika Panda's kinematics and inertias,
  written here from published parameters:

  * kinematics: Franka's modified (Craig) Denavit-Hartenberg table, joint i with (a_{i-1}, d_i,
    alpha_{i-1}): (0, 0.333, 0), (0, 0, -pi/2), (0, 0.316, pi/2), (0.0825, 0, pi/2),
    (-0.0825, 0.384, -pi/2), (0, 0, pi/2), (0.088, 0, pi/2), flange (0, 0.107, 0). Body i sits at
    (a_{i-1}, -sin(alpha_{i-1}) d_i, cos(alpha_{i-1}) d_i) in its parent, turned by
    Rx(alpha_{i-1}); its joint turns about its z axis.
  * inertias: the identified link masses, centres of mass and inertia tensors of Gaz, Cognetti,
    Oliva, Robuffo Giordano and De Luca (IEEE RA-L 2019), as published with franka_description;
    the peg and the wrist sensor as a 0.2 kg box.
  * limits (Franka's datasheet): joint ranges, velocity limits 2.175 / 2.61 rad/s, torque limits
    87 N m (joints 1-4) and 12 N m (5-7). MuJoCo clamps the total actuator torque at each joint
    (actuatorfrcrange); gravity compensation goes through the actuators too (actuatorgravcomp),
    so it counts against the limits.
  * collision: one capsule per link (contype 2) that touches the fixture but neither the other
    links nor the peg; the peg (contype 1) touches the fixture.

  * the tool: the peg hangs from the flange on a compliant mount, three sprung slides (joints
    wrist_x, wrist_y: 5000 N/m; wrist_z: 8000 N/m; damping 40 N s/m), the translational part of
    the remote-centre-compliance devices real insertion tools carry. It decouples the 0.2 kg peg
    from the arm's 2-9 kg of operational-space inertia when it meets the part: without it the
    arm's impacts broke the 10 N side-load limit whatever the stiffness (the expert replay
    inserted 31% of 200 episodes, the best constant 38-42%). At 12000 N/m across, the arm's
    expert replay still broke the side-load limit on impact in 31 of 200 calibration episodes;
    5000 N/m (a soft remote-centre-compliance device) left 6-13.
  * the peg's bottom edges are rounded (1.5 mm), as on the floating peg (see its MJCF).

  Contract with the tasks and the controller: bodies peg; sites tcp (peg tip, frame = world frame
  when the peg points straight down), tcp_ctrl (the controlled point on the flange: where the tip
  is when the mount spring is at rest), ft (wrist force/torque sensor, sensors ft_force
  ft_torque); joints joint1..joint7 first; actuators k1 k2 k3 (the Cartesian impedance: `general`
  actuators with site transmission tcp_ctrl -> ref, rewritten every control step, mapped to joint
  torques by J^T) and r1 r2 r3 (a fixed rotational impedance of the tool, 150 N m/rad, 4 N m s/rad).
-->
<mujoco model="arm">
  <default>
    <default class="link">
      <geom type="capsule" contype="2" conaffinity="0" rgba="0.92 0.92 0.94 1" density="0"/>
      <joint type="hinge" axis="0 0 1" damping="0.5" armature="0.1" frictionloss="0.3"
             actuatorfrclimited="true" actuatorgravcomp="true"/>
    </default>
  </default>

  <worldbody>
    <camera name="overview" pos="0.7 -1.3 0.6" xyaxes="0.793 0.61 0 -0.171 0.223 0.96"
            fovy="40"/>
    <!-- A stand that lifts the part (visual only): the arm stands on the floor, which the Arm
         class moves down to the arm's base. -->
    <geom name="stand" type="box" pos="0 0 -0.15" size="0.07 0.07 0.09" rgba="0.5 0.45 0.4 1"
          contype="0" conaffinity="0" group="1"/>
    <body name="link0" pos="-0.56 0 -0.24" gravcomp="1">
      <inertial pos="-0.041018 -0.00014 0.049974" mass="0.629769"
                fullinertia="0.00315 0.00388 0.004285 8.2904e-07 0.00015 8.2299e-06"/>
      <geom class="link" fromto="0 0 0 0 0 0.2" size="0.07"/>
      <body name="link1" pos="0 0 0.333" gravcomp="1">
        <inertial pos="0.003875 0.002081 -0.04762" mass="4.970684"
                  fullinertia="0.70337 0.70661 0.009117 -0.000139 0.006772 0.019169"/>
        <joint name="joint1" class="link" range="-2.8973 2.8973" actuatorfrcrange="-87 87"/>
        <geom class="link" fromto="0 0 -0.13 0 0 0" size="0.06"/>
        <body name="link2" quat="0.70710678 -0.70710678 0 0" gravcomp="1">
          <inertial pos="-0.003141 -0.02872 0.003495" mass="0.646926"
                    fullinertia="0.007962 0.02811 0.025995 -0.003925 0.010254 0.000704"/>
          <joint name="joint2" class="link" range="-1.7628 1.7628" actuatorfrcrange="-87 87"/>
          <geom class="link" fromto="0 0 0 0 -0.2 0" size="0.06"/>
          <body name="link3" pos="0 -0.316 0" quat="0.70710678 0.70710678 0 0" gravcomp="1">
            <inertial pos="0.027518 0.039252 -0.066502" mass="3.228604"
                      fullinertia="0.037242 0.036155 0.01083 -0.004761 -0.011396 -0.012805"/>
            <joint name="joint3" class="link" range="-2.8973 2.8973" actuatorfrcrange="-87 87"/>
            <geom class="link" fromto="0 0 -0.12 0 0 0" size="0.055"/>
            <geom class="link" fromto="0 0 0 0.0825 0 0" size="0.055"/>
            <body name="link4" pos="0.0825 0 0" quat="0.70710678 0.70710678 0 0" gravcomp="1">
              <inertial pos="-0.05317 0.104419 0.027454" mass="3.587895"
                        fullinertia="0.025853 0.019552 0.028323 0.007796 -0.001332 0.008641"/>
              <joint name="joint4" class="link" range="-3.0718 -0.0698" actuatorfrcrange="-87 87"/>
              <geom class="link" fromto="0 0 0 -0.0825 0.1 0" size="0.055"/>
              <geom class="link" fromto="-0.0825 0.1 0 -0.0825 0.3 0" size="0.055"/>
              <body name="link5" pos="-0.0825 0.384 0" quat="0.70710678 -0.70710678 0 0"
                    gravcomp="1">
                <inertial pos="-0.011953 0.041065 -0.038437" mass="1.225946"
                          fullinertia="0.035549 0.029474 0.008627 -0.002117 -0.004037 0.000229"/>
                <joint name="joint5" class="link" range="-2.8973 2.8973" actuatorfrcrange="-12 12"/>
                <geom class="link" fromto="0 0 -0.22 0 0 -0.05" size="0.05"/>
                <body name="link6" quat="0.70710678 0.70710678 0 0" gravcomp="1">
                  <inertial pos="0.060149 -0.014117 -0.010517" mass="1.666555"
                            fullinertia="0.001964 0.004354 0.005433 0.000109 -0.001158 0.000341"/>
                  <joint name="joint6" class="link" range="-0.0175 3.7525"
                         actuatorfrcrange="-12 12"/>
                  <geom class="link" fromto="0 0 0 0.088 0 0" size="0.045"/>
                  <body name="link7" pos="0.088 0 0" quat="0.70710678 0.70710678 0 0"
                        gravcomp="1">
                    <inertial pos="0.010517 -0.004252 0.061597" mass="0.735522"
                              fullinertia="0.012516 0.010027 0.004815 -0.000428 -0.001196 -0.000741"/>
                    <joint name="joint7" class="link" range="-2.8973 2.8973"
                           actuatorfrcrange="-12 12"/>
                    <geom class="link" fromto="0 0 0 0 0 0.07" size="0.04"/>
                    <!-- The flange, 0.107 m along link 7's z axis; the sensor, then the peg. -->
                    <body name="flange" pos="0 0 0.107" gravcomp="1">
                      <site name="ft" pos="0 0 0" size="0.003"/>
                      <!-- The controlled point: where the tip would be on a rigid tool. -->
                      <site name="tcp_ctrl" pos="0 0 0.06" quat="0 1 0 0" size="0.002"
                            rgba="0 1 0 0.5"/>
                      <body name="peg" pos="0 0 0" gravcomp="1">
                        <!-- The compliant tool mount: three sprung slides. -->
                        <joint name="wrist_x" type="slide" axis="1 0 0" stiffness="5000"
                               damping="40" armature="1e-3"/>
                        <joint name="wrist_y" type="slide" axis="0 1 0" stiffness="5000"
                               damping="40" armature="1e-3"/>
                        <joint name="wrist_z" type="slide" axis="0 0 1" stiffness="8000"
                               damping="40" armature="1e-3"/>
                        <geom name="peg" type="box" size="0.01 0.01 0.02925" pos="0 0 0.02925"
                              mass="0.2" material="peg"/>
                        <geom type="capsule" size="0.0015" fromto="0.0085 -0.0085 0.05850 0.0085 0.0085 0.05850" mass="0.001" material="peg"
                              contype="4" conaffinity="0"/>
                        <geom type="capsule" size="0.0015" fromto="-0.0085 -0.0085 0.05850 -0.0085 0.0085 0.05850" mass="0.001" material="peg"
                              contype="4" conaffinity="0"/>
                        <geom type="capsule" size="0.0015" fromto="-0.0085 0.0085 0.05850 0.0085 0.0085 0.05850" mass="0.001" material="peg"
                              contype="4" conaffinity="0"/>
                        <geom type="capsule" size="0.0015" fromto="-0.0085 -0.0085 0.05850 0.0085 -0.0085 0.05850" mass="0.001" material="peg"
                              contype="4" conaffinity="0"/>
                        <!-- The tip, 60 mm out; its frame is the world frame when the peg points
                             down (a half turn about x from the flange). -->
                        <site name="tcp" pos="0 0 0.06" quat="0 1 0 0" size="0.002"
                              rgba="1 0 0 1"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="k1" site="tcp_ctrl" refsite="ref" gear="1 0 0 0 0 0" gaintype="fixed"
             biastype="affine" gainprm="500" biasprm="0 -500 -50"/>
    <general name="k2" site="tcp_ctrl" refsite="ref" gear="0 1 0 0 0 0" gaintype="fixed"
             biastype="affine" gainprm="500" biasprm="0 -500 -50"/>
    <general name="k3" site="tcp_ctrl" refsite="ref" gear="0 0 1 0 0 0" gaintype="fixed"
             biastype="affine" gainprm="500" biasprm="0 -500 -50"/>
    <general name="r1" site="tcp_ctrl" refsite="ref" gear="0 0 0 1 0 0" gaintype="fixed"
             biastype="affine" gainprm="0" biasprm="0 -150 -4"/>
    <general name="r2" site="tcp_ctrl" refsite="ref" gear="0 0 0 0 1 0" gaintype="fixed"
             biastype="affine" gainprm="0" biasprm="0 -150 -4"/>
    <general name="r3" site="tcp_ctrl" refsite="ref" gear="0 0 0 0 0 1" gaintype="fixed"
             biastype="affine" gainprm="0" biasprm="0 -150 -4"/>
  </actuator>

  <sensor>
    <force name="ft_force" site="ft"/>
    <torque name="ft_torque" site="ft"/>
  </sensor>
</mujoco>
