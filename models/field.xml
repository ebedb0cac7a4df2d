<!--
  The soccer field of Asada et al. (section 7.1) at 1 unit = 1 cm, here in metres:
  a 2.0 m x 2.0 m square centred at the origin with low walls, and a blue goal
  0.50 m wide and 0.10 m high at the centre of the +y side. The goal line is
  y = +1.0; a ball whose centre passes y = 1.0 + its radius between the posts
  has scored. The ball is red, 6 cm in diameter.

  mjsoccer.tasks.model attaches robot.xml twice at run time, each on a free
  joint: the learner as "robot/" and the yellow enemy as "enemy/".
-->
<mujoco model="field">
  <compiler angle="radian" autolimits="true"/>
  <!-- 1/150 s, five physics steps per 1/30 s control step (mjsoccer.tasks.soccer
       derives the substeps from it). It was 1/300 s x 10 (commit f15b6c3). Half
       the steps alone ran one MjData at 2.25x the control steps/s (random motors,
       one run on a 2-core machine); with robot.xml's tyre spheres and contact
       bits the whole change runs one MjData at 1.85-1.96x and a batch of 128 on
       two threads at 1.77-1.97x (the bench's compare-models option against
       f15b6c3: medians of interleaved runs of 9-15 rounds; README "Benchmark"). The world stays the
       same within the figures of tests/test_world_figures.py (drive, spin,
       roll-out, push, contacts); the contacts' default time constant, 0.02 s, is
       still 3 timesteps. -->
  <option timestep="0.006666666666666667" integrator="implicitfast" cone="pyramidal"/>
  <visual>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.45 0.45 0.45" specular="0 0 0"/>
    <quality shadowsize="0"/>
    <global offwidth="640" offheight="640"/>
    <!-- Near clip 0.002 x extent (about 8 mm): a ball touching the robot stays in view. -->
    <map znear="0.002"/>
  </visual>

  <default>
    <default class="field">
      <!-- Contact bits (see robot.xml): 1 "floor", 2 "bodies". Walls and goal meet
           the bodies (shells and ball); the floor meets what robot.xml lets touch
           it (tyres, casters) and the ball. -->
      <default class="wall">
        <geom type="box" material="wall_paint" condim="3" friction="0.3 0.005 0.0001"
              contype="2" conaffinity="2"/>
      </default>
      <default class="goal">
        <geom type="box" material="wall_paint" condim="3" friction="0.3 0.005 0.0001"
              contype="2" conaffinity="2"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="turf" rgba="0.25 0.5 0.25 1"/>
    <material name="outside" rgba="0.45 0.45 0.42 1"/>
    <material name="wall_paint" rgba="0.85 0.85 0.85 1"/>
    <material name="goal_paint" rgba="0.1 0.2 0.9 1"/>
    <material name="ball_paint" rgba="0.9 0.1 0.1 1"/>
  </asset>

  <worldbody>
    <light name="top_light" pos="0 0 3" dir="0 0 -1" directional="true" castshadow="false"
           diffuse="0.5 0.5 0.5" specular="0 0 0"/>
    <camera name="overhead" pos="0 0.05 2.9" xyaxes="1 0 0 0 1 0" fovy="46"/>
    <geom name="floor" class="field" type="plane" size="1.6 1.6 0.05" material="outside"
          condim="3" friction="0.8 0.005 0.0001" contype="1" conaffinity="0"/>
    <geom name="turf" class="field" type="box" size="1 1 0.0005" pos="0 0 -0.0004"
          material="turf" contype="0" conaffinity="0"/>

    <!-- Low walls, 8 cm high and 2 cm thick, inner faces on the field's edges. -->
    <geom name="wall_south" class="wall" size="1.02 0.01 0.04" pos="0 -1.01 0.04"/>
    <geom name="wall_west" class="wall" size="0.01 1.02 0.04" pos="-1.01 0 0.04"/>
    <geom name="wall_east" class="wall" size="0.01 1.02 0.04" pos="1.01 0 0.04"/>
    <geom name="wall_north_west" class="wall" size="0.385 0.01 0.04" pos="-0.635 1.01 0.04"/>
    <geom name="wall_north_east" class="wall" size="0.385 0.01 0.04" pos="0.635 1.01 0.04"/>

    <!-- The goal, 0.15 m deep: white posts, crossbar and side panels, and a blue back
         panel. The robot sees the goal as that flat blue panel, so perspective makes
         its nearer edge the taller one: the orientation cue of section 5.1. -->
    <body name="goal" pos="0 1 0">
      <geom name="goal_post_left" class="goal" size="0.01 0.01 0.05" pos="-0.26 0.0 0.05"/>
      <geom name="goal_post_right" class="goal" size="0.01 0.01 0.05" pos="0.26 0.0 0.05"/>
      <geom name="goal_crossbar" class="goal" size="0.27 0.01 0.01" pos="0 0.0 0.11"/>
      <geom name="goal_side_left" class="goal" size="0.01 0.075 0.05" pos="-0.26 0.075 0.05"/>
      <geom name="goal_side_right" class="goal" size="0.01 0.075 0.05" pos="0.26 0.075 0.05"/>
      <geom name="goal_back" class="goal" size="0.27 0.01 0.05" pos="0 0.16 0.05"
            material="goal_paint"/>
    </body>

    <body name="ball" pos="0 0 0.03">
      <freejoint name="ball_joint"/>
      <!-- 45 g. Rolling friction 1e-3 m stops a ball rolling at 0.3 m/s in about 0.57 m
           (5.6 s), as a small ball on carpet does (measured; tests/test_models.py).
           MuJoCo's soft rolling constraint brakes far less than the rigid estimate
           a = (5/7) g mu / r: at 3e-4 m the ball still rolled at 0.27 m/s after 5 s, so
           every touch was a kick to the nearest wall. -->
      <geom name="ball_geom" type="sphere" size="0.03" mass="0.045" material="ball_paint"
            condim="6" friction="0.6 0.005 0.001" contype="2" conaffinity="3"/>
    </body>

  </worldbody>
</mujoco>
