<!-- The peg-in-hole task with the 7-DoF arm: scene, then robot, then task. -->
<mujoco model="peg_in_hole_arm">
  <include file="scene.xml"/>
  <include file="robots/arm.xml"/>
  <include file="tasks/peg_in_hole.xml"/>
</mujoco>
