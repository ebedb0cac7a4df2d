<!--
  A small two-motor differential-drive soccer robot (power-wheeled steering).

  Body 0.16 m wide (y) and 0.20 m long (x), forward is +x. Two driven wheels
  sit in wheel wells inside the body's width; two frictionless ball casters,
  front and back, are the passive support. A horizontal camera (no tilt) on a
  short mast above the centre looks along +x at 0.08 m: over the low chassis
  (top 0.055 m, out of its view) and over a ball it pushes (top 0.06 m), whose
  upper part stays in view even when it touches the bumper.

  The scene attaches this model twice: once as the learner ("robot/"), once as
  the enemy ("enemy/", repainted yellow by mjsoccer.tasks.model).
-->
<mujoco model="robot">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="robot">
      <!-- Collision filtering (issue: physics at half the cost). Two contype bits:
           1 "floor" (field.xml's floor) and 2 "bodies" (shells, ball, walls, goal).
           A pair is tested when one's contype meets the other's conaffinity, so
           the parts that can only ever touch the floor (tyres, casters) test the
           floor alone, and the parts that cannot touch anything (the mast, the
           tyres' visual cylinders) test nothing. Filtering alone ran one MjData of
           the model before this change (f15b6c3) at 1.19x the control steps/s. -->
      <!-- The shell both collides and is seen (group 2, shown by default). -->
      <default class="collision">
        <geom group="2" condim="3" friction="0.4 0.005 0.0001" contype="2" conaffinity="2"/>
      </default>
      <!-- Seen, never touching: the mast sits inside the shell's footprint above it,
           and the tyres' cylinders inside the wheel wells. -->
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0"/>
        <default class="wheel">
          <geom type="cylinder" size="0.03 0.008" material="wheel_paint"/>
        </default>
      </default>
      <!-- Touching the floor only: the casters (seen) and the tyres' contact spheres
           (group 3, hidden from every camera). -->
      <default class="floor_contact">
        <geom contype="0" conaffinity="1" condim="3"/>
        <default class="caster">
          <geom type="sphere" size="0.015" condim="1" friction="0" group="2"
                material="wheel_paint"/>
        </default>
        <!-- A tyre meets the floor as two spheres of its radius on its axle, one at
             each edge of its 16 mm tread, where MuJoCo's cylinder-plane test put its
             two contacts: the same two points (and the same scrub when the robot
             turns on the spot), at a sphere-plane test's cost. A single sphere
             under the middle of the tread was cheaper still (1.17x this model's
             control steps/s for one MjData) but turned on the
             spot 10 % faster: no scrub. The spheres reach 2 cm past the shell's side, which does not
             matter: they test the floor alone. -->
        <default class="tyre_contact">
          <geom type="sphere" size="0.03" group="3" mass="0" friction="1.2 0.01 0.0001"
                rgba="0 0 0 0"/>
        </default>
      </default>
      <default class="wheel_joint">
        <joint type="hinge" axis="0 1 0" damping="0.0002" armature="0.0001"/>
      </default>
      <default class="motor">
        <!-- Target wheel speed in rad/s; 10 rad/s x 0.03 m radius = 0.3 m/s. -->
        <velocity kv="0.05" ctrlrange="-10 10" forcerange="-0.3 0.3"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="body_paint" rgba="0.22 0.22 0.25 1"/>
    <material name="wheel_paint" rgba="0.08 0.08 0.08 1"/>
  </asset>

  <worldbody>
    <body name="chassis" childclass="robot">
      <inertial pos="0.025 0 0.035" mass="0.9" diaginertia="0.002 0.003 0.004"/>
      <geom name="shell" class="collision" type="box" size="0.1 0.08 0.02" pos="0 0 0.035"
            material="body_paint" mass="0"/>
      <geom name="mast" class="visual" type="box" size="0.008 0.008 0.015" pos="-0.01 0 0.07"
            material="body_paint" mass="0"/>
      <!-- Three-point support: the wheels and the front caster; the centre of mass
           sits ahead of the axle. The rear caster rides 3 mm above the floor and
           only catches the body when it pitches back under hard acceleration. -->
      <geom name="front_caster" class="caster" pos="0.08 0 0.015"/>
      <geom name="rear_caster" class="caster" pos="-0.08 0 0.018"/>
      <!-- Horizontal camera, 30 degree horizontal visual angle. MuJoCo's fovy is the
           vertical angle: fovy = 2 atan(tan(30/2) * H / W) = 22.727 degrees for a
           4:3 image. mjsoccer.tasks recomputes it for other aspect ratios. -->
      <camera name="eye" pos="0 0 0.08" xyaxes="0 -1 0 0 0 1" fovy="22.727"/>
      <body name="left_wheel" pos="0 0.07 0.03">
        <joint name="left_wheel_hinge" class="wheel_joint"/>
        <geom name="left_tyre" class="wheel" euler="1.5707963 0 0" mass="0.05"/>
        <geom name="left_tyre_contact_outer" class="tyre_contact" pos="0 0.008 0"/>
        <geom name="left_tyre_contact_inner" class="tyre_contact" pos="0 -0.008 0"/>
      </body>
      <body name="right_wheel" pos="0 -0.07 0.03">
        <joint name="right_wheel_hinge" class="wheel_joint"/>
        <geom name="right_tyre" class="wheel" euler="1.5707963 0 0" mass="0.05"/>
        <geom name="right_tyre_contact_inner" class="tyre_contact" pos="0 0.008 0"/>
        <geom name="right_tyre_contact_outer" class="tyre_contact" pos="0 -0.008 0"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <velocity name="left_motor" class="motor" joint="left_wheel_hinge"/>
    <velocity name="right_motor" class="motor" joint="right_wheel_hinge"/>
  </actuator>
</mujoco>
