<!-- The peg-in-hole task with the floating-peg robot: scene, then robot, then task. -->
<mujoco model="peg_in_hole_floating_peg">
  <include file="scene.xml"/>
  <include file="robots/floating_peg.xml"/>
  <include file="tasks/peg_in_hole.xml"/>
</mujoco>
