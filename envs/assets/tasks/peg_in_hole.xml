<!--
  Task "peg in hole": a square hole in a fixture, 35 mm deep, whose entry edge is rounded with a
  3 mm radius (the capture range: a peg landing on it is guided in).
  The hole body is moved per episode: its height (the part's top face), its registration error
  (the lateral offset between the fixture the demonstration was made on and this one) and a small
  tilt; each side's geoms are moved along the side's outward normal to set the clearance.

  Built from primitives only (boxes and capsules), so that MuJoCo's dedicated box-box and
  capsule-box collisions apply: per side a vertical wall (inner face x = 10.25 mm nominal, from
  35 mm down to 3 mm down), a top slab and an edge capsule tangent to both (the fillet).

  A `contact` sensor sums the contact force on the peg (world frame); the task checks it at every
  physics step.

  Names used by the code: body hole; geoms wall_*, top_*, edge_* (sides px nx py ny),
  bottom; sensor peg_contact.
-->
<mujoco model="peg_in_hole_task">
  <default>
    <!-- Frictionless part (priority: its condim wins over the peg's). MuJoCo's soft friction
         inflates the normal force of a fast-sliding contact (at 0.1 m/s a 3.5 N side load read as
         10 N, whatever the friction coefficient), which would turn the side-load limit into a
         speed limit; without friction the side load is what pushes the peg sideways. -->
    <default class="wall">
      <geom type="box" material="fixture" priority="1" condim="1" conaffinity="3"/>
    </default>
    <!-- The top faces and the rounded entry also take contype 4: the peg's rounded bottom edges,
         which touch nothing else (the peg's box meets the walls). -->
    <default class="top">
      <geom type="box" material="fixture" priority="1" condim="1" conaffinity="7"/>
    </default>
    <default class="edge">
      <geom type="capsule" material="fixture" priority="1" condim="1" conaffinity="7"/>
    </default>
  </default>

  <worldbody>
    <body name="hole" pos="0 0 0">
      <geom name="wall_px" class="wall" pos="0.02525 0 -0.019" size="0.015 0.05 0.016" euler="0 0 0"/>
      <geom name="top_px" class="top" pos="0.02675 0 -0.0015" size="0.0135 0.05 0.0015" euler="0 0 0"/>
      <geom name="edge_px" class="edge" pos="0.01325 0 -0.003" size="0.003 0.01325" zaxis="0 1 0"/>
      <geom name="wall_nx" class="wall" pos="-0.02525 0 -0.019" size="0.015 0.05 0.016" euler="0 0 3.14159265358979"/>
      <geom name="top_nx" class="top" pos="-0.02675 0 -0.0015" size="0.0135 0.05 0.0015" euler="0 0 3.14159265358979"/>
      <geom name="edge_nx" class="edge" pos="-0.01325 0 -0.003" size="0.003 0.01325" zaxis="0 -1 0"/>
      <geom name="wall_py" class="wall" pos="0 0.02525 -0.019" size="0.015 0.05 0.016" euler="0 0 1.5707963267949"/>
      <geom name="top_py" class="top" pos="0 0.02675 -0.0015" size="0.0135 0.05 0.0015" euler="0 0 1.5707963267949"/>
      <geom name="edge_py" class="edge" pos="0 0.01325 -0.003" size="0.003 0.01325" zaxis="-1 0 0"/>
      <geom name="wall_ny" class="wall" pos="0 -0.02525 -0.019" size="0.015 0.05 0.016" euler="0 0 -1.5707963267949"/>
      <geom name="top_ny" class="top" pos="0 -0.02675 -0.0015" size="0.0135 0.05 0.0015" euler="0 0 -1.5707963267949"/>
      <geom name="edge_ny" class="edge" pos="0 -0.01325 -0.003" size="0.003 0.01325" zaxis="1 0 0"/>
      <geom name="bottom" class="wall" size="0.04 0.04 0.005" pos="0 0 -0.04"/>
    </body>
  </worldbody>

  <sensor>
    <contact name="peg_contact" body1="peg" data="force" reduce="netforce"/>
  </sensor>
</mujoco>
