<!--
  The learner's body: a planar 3-link arm over a table, a hand and a puck.
  Lengths are metres; the experiments speak paper units, mapped by
  gavagai.body.units.SCALE (0.05 m per unit). The base sits on the robot's side,
  at paper (0.25, -4.25), so that the whole paper workspace plus a 0.75-unit margin
  is reachable with every joint clear of its limit (tests/test_body.py).
  Only the hand touches the puck (contype/conaffinity bit 2); the puck slides on
  x/y slide joints plus a yaw hinge, floating 1 mm above the table so that its
  friction comes from the joints, not from table penetration. That friction is
  viscous (damping, the same on both joints, so the same in every direction):
  a Coulomb frictionloss per slide joint resists x and y separately, and a push
  22.5 degrees off an axis slid to the axis (19 degrees off the hand's heading;
  tests/test_body.py pushes along 16 headings).
-->
<mujoco model="gavagai_planar_arm">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" gravity="0 0 -9.81"/>

  <visual>
    <global offwidth="1280" offheight="1280"/>
    <quality shadowsize="0" offsamples="2"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.5 0.5 0.5" specular="0.05 0.05 0.05"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.93 0.92 0.88" rgb2="0.89 0.88 0.84"
             width="512" height="512" mark="edge" markrgb="0.80 0.79 0.75"/>
    <material name="table" texture="grid" texrepeat="9 9" reflectance="0"/>
    <material name="link" rgba="0.22 0.30 0.42 1"/>
    <material name="joint" rgba="0.12 0.15 0.20 1"/>
    <material name="hand" rgba="0.95 0.45 0.05 1"/>
    <material name="puck" rgba="0.10 0.62 0.35 1"/>
    <material name="base" rgba="0.35 0.35 0.38 1"/>
  </asset>

  <default>
    <joint type="hinge" axis="0 0 1" damping="0.02" armature="0.001" limited="true"/>
    <geom contype="0" conaffinity="0" friction="0.3 0.005 0.0001"/>
    <motor ctrllimited="true" gear="1"/>
  </default>

  <worldbody>
    <light name="sun" pos="0 0 1.5" dir="0 0 -1" diffuse="0.55 0.55 0.55" castshadow="false"/>
    <!-- Top-down orthographic view; fovy is the vertical extent in metres. -->
    <camera name="top" pos="0.0125 -0.0125 1.0" xyaxes="1 0 0 0 1 0" projection="orthographic" fovy="0.46"/>
    <geom name="table" type="box" pos="0.0125 -0.0125 -0.005" size="0.25 0.25 0.005" material="table"
          contype="1" conaffinity="1"/>

    <body name="base" pos="0.0125 -0.2125 0.02">
      <geom name="base" type="cylinder" size="0.02 0.02" pos="0 0 -0.005" material="base"/>
      <body name="link1">
        <joint name="shoulder" range="-30 210"/>
        <geom name="link1" type="capsule" fromto="0 0 0 0.166667 0 0" size="0.008" mass="0.25" material="link"/>
        <geom name="joint1" type="cylinder" size="0.011 0.011" material="joint" mass="0"/>
        <body name="link2" pos="0.166667 0 0">
          <joint name="elbow" range="-160 160"/>
          <geom name="link2" type="capsule" fromto="0 0 0 0.166667 0 0" size="0.007" mass="0.25" material="link"/>
          <geom name="joint2" type="cylinder" size="0.010 0.010" material="joint" mass="0"/>
          <body name="link3" pos="0.166667 0 0">
            <joint name="wrist" range="-160 160"/>
            <geom name="link3" type="capsule" fromto="0 0 0 0.166667 0 0" size="0.006" mass="0.25" material="link"/>
            <geom name="joint3" type="cylinder" size="0.009 0.009" material="joint" mass="0"/>
            <body name="hand" pos="0.166667 0 0">
              <!-- The hand reaches down to puck height; it is the only thing that touches the puck. -->
              <geom name="hand" type="sphere" pos="0 0 -0.01" size="0.006" mass="0.02" material="hand"
                    contype="2" conaffinity="2" condim="3"/>
              <site name="hand" pos="0 0 -0.01" size="0.003" rgba="1 1 1 1"/>
              <!-- Visual only: a disc on top of the wrist so the camera sees the hand. -->
              <geom name="hand_marker" type="cylinder" pos="0 0 0.011" size="0.011 0.001" material="hand" mass="0"/>
            </body>
          </body>
        </body>
      </body>
    </body>

    <body name="puck" pos="0 0 0.0065">
      <joint name="puck_x" type="slide" axis="1 0 0" limited="false" damping="0.5" armature="0"/>
      <joint name="puck_y" type="slide" axis="0 1 0" limited="false" damping="0.5" armature="0"/>
      <joint name="puck_yaw" type="hinge" axis="0 0 1" limited="false" damping="0.0005" armature="0"/>
      <geom name="puck" type="cylinder" size="0.012 0.0055" mass="0.05" material="puck"
            contype="2" conaffinity="2" condim="3"/>
      <geom name="puck_mark" type="box" pos="0.005 0 0.0056" size="0.004 0.001 0.0001" rgba="1 1 1 1" mass="0"/>
      <site name="puck" size="0.002" rgba="0 0 0 0"/>
    </body>
  </worldbody>

  <!--
    Torque limits (N m), at least twice the peak torques the controller asked
    for on the sane workload: `gavagai run` of exp1, exp2 and exp2_beyond (seed 0,
    every demonstration replay and every closed-loop reproduction of both
    learners) peaked at 3.45, 3.37 and 1.86 N m (shoulder, elbow, wrist), with
    the controller's null-space posture of gavagai/body/controller.py; the peaks
    are the one-step acceleration impulses at policy-period boundaries of
    reproductions (before that change the shoulder peaked at 5.14, hence its 11).
    Teacher replays alone (5 demonstrations of every task of the three specs)
    stay under 0.80, 0.59 and 0.21. MuJoCo clamps the torques to these ranges.
  -->
  <actuator>
    <motor name="shoulder" joint="shoulder" ctrlrange="-11 11"/>
    <motor name="elbow" joint="elbow" ctrlrange="-7 7"/>
    <motor name="wrist" joint="wrist" ctrlrange="-4 4"/>
  </actuator>
</mujoco>
