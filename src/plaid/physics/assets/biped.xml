<!--
  pd-biped: a planar humanoid of an average adult (1.75 m, 70 kg), authored for plaid.

  Frame: x forward, z up; the character moves in the x-z plane (y is only used to draw the
  near and far limbs apart). Every hinge turns about -y, so a positive angle is counter-clockwise
  in the side view with x to the right: hip, shoulder and elbow flexion, ankle dorsiflexion
  (toes up) and a backward lean of the root are positive; knee flexion is negative.

  Segment lengths and masses: Winter, "Biomechanics and Motor Control of Human Movement" (2009),
  table 4.1, for H = 1.75 m and M = 70 kg (mass fractions: trunk 0.497, head and neck 0.081,
  thigh 0.100, shank 0.0465, foot 0.0145, upper arm 0.028, forearm and hand 0.022).
  Joint limits: the authors' released character (see docs/MODEL.md). Torque limits: the paper.

  The terrain height field is sized by plaid.physics.biped.build_model from the terrain settings;
  its size here is a placeholder. Body geoms collide with the terrain only (contype 1 /
  conaffinity 0 against the terrain's 0 / 1), never with each other. Each foot touches the ground
  through a heel and a toe sphere (its box is drawn and weighed, not collided): a box on a height
  field makes about 15 contacts, the two spheres 4, and the step costs 2.6x less (docs/DECISIONS.md).
-->
<mujoco model="pd-biped">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0020833333333333333" integrator="implicitfast" gravity="0 0 -9.81"/>

  <default>
    <joint type="hinge" axis="0 -1 0" armature="0.02" damping="0.5"/>
    <geom contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001" rgba="0.75 0.55 0.4 1"/>
    <position ctrllimited="true" forcelimited="true"/>
    <default class="hip">
      <joint range="-0.5 2.57"/>
      <position kp="800" kv="60" ctrlrange="-0.5 2.57" forcerange="-150 150"/>
    </default>
    <default class="knee">
      <joint range="-3.0 0.0"/>
      <position kp="800" kv="50" ctrlrange="-3.0 0.0" forcerange="-125 125"/>
    </default>
    <default class="ankle">
      <joint range="-1.57 1.57"/>
      <position kp="800" kv="30" ctrlrange="-1.57 1.57" forcerange="-100 100"/>
    </default>
    <default class="shoulder">
      <joint range="-1.2 3.0"/>
      <position kp="300" kv="20" ctrlrange="-1.2 3.0" forcerange="-100 100"/>
    </default>
    <default class="elbow">
      <joint range="0.0 2.8"/>
      <position kp="200" kv="12" ctrlrange="0.0 2.8" forcerange="-75 75"/>
    </default>
    <default class="neck">
      <joint range="-0.57 0.57"/>
      <position kp="200" kv="15" ctrlrange="-0.57 0.57" forcerange="-50 50"/>
    </default>
  </default>

  <asset>
    <hfield name="terrain" nrow="2" ncol="2" size="1 0.5 1 0.1"/>
  </asset>

  <worldbody>
    <light pos="0 -4 6" dir="0 1 -1" directional="true"/>
    <geom name="terrain" type="hfield" hfield="terrain" contype="0" conaffinity="1" rgba="0.45 0.5 0.45 1"/>

    <body name="torso" pos="0 0 0.93">
      <joint name="root_x" type="slide" axis="1 0 0" armature="0" damping="0"/>
      <joint name="root_z" type="slide" axis="0 0 1" armature="0" damping="0"/>
      <joint name="root_pitch" type="hinge" axis="0 -1 0" armature="0" damping="0"/>
      <geom name="torso" type="box" size="0.1 0.09 0.27" pos="0 0 0.25" mass="34.79"/>
      <site name="root" pos="0 0 0" size="0.02"/>

      <body name="head" pos="0 0 0.54">
        <joint name="neck" class="neck"/>
        <geom name="head" type="sphere" size="0.11" pos="0.01 0 0.16" mass="5.67"/>
      </body>

      <body name="right_upper_arm" pos="0 -0.2 0.5">
        <joint name="right_shoulder" class="shoulder"/>
        <geom name="right_upper_arm" type="capsule" fromto="0 0 0 0 0 -0.29" size="0.04" mass="1.96"/>
        <body name="right_forearm" pos="0 0 -0.31">
          <joint name="right_elbow" class="elbow"/>
          <geom name="right_forearm" type="capsule" fromto="0 0 0 0 0 -0.36" size="0.035" mass="1.54"/>
        </body>
      </body>

      <body name="left_upper_arm" pos="0 0.2 0.5">
        <joint name="left_shoulder" class="shoulder"/>
        <geom name="left_upper_arm" type="capsule" fromto="0 0 0 0 0 -0.29" size="0.04" mass="1.96"/>
        <body name="left_forearm" pos="0 0 -0.31">
          <joint name="left_elbow" class="elbow"/>
          <geom name="left_forearm" type="capsule" fromto="0 0 0 0 0 -0.36" size="0.035" mass="1.54"/>
        </body>
      </body>

      <body name="right_thigh" pos="0 -0.09 0">
        <joint name="right_hip" class="hip"/>
        <geom name="right_thigh" type="capsule" fromto="0 0 -0.03 0 0 -0.39" size="0.065" mass="7.0"/>
        <body name="right_shin" pos="0 0 -0.43">
          <joint name="right_knee" class="knee"/>
          <geom name="right_shin" type="capsule" fromto="0 0 -0.02 0 0 -0.38" size="0.05" mass="3.255"/>
          <body name="right_foot" pos="0 0 -0.43">
            <joint name="right_ankle" class="ankle"/>
            <geom name="right_foot" type="box" size="0.13 0.045 0.035" pos="0.07 0 -0.035" mass="1.015" contype="0"/>
            <geom name="right_heel" type="sphere" size="0.03" pos="-0.03 0 -0.04" mass="0.001"/>
            <geom name="right_toe" type="sphere" size="0.03" pos="0.17 0 -0.04" mass="0.001"/>
          </body>
        </body>
      </body>

      <body name="left_thigh" pos="0 0.09 0">
        <joint name="left_hip" class="hip"/>
        <geom name="left_thigh" type="capsule" fromto="0 0 -0.03 0 0 -0.39" size="0.065" mass="7.0"/>
        <body name="left_shin" pos="0 0 -0.43">
          <joint name="left_knee" class="knee"/>
          <geom name="left_shin" type="capsule" fromto="0 0 -0.02 0 0 -0.38" size="0.05" mass="3.255"/>
          <body name="left_foot" pos="0 0 -0.43">
            <joint name="left_ankle" class="ankle"/>
            <geom name="left_foot" type="box" size="0.13 0.045 0.035" pos="0.07 0 -0.035" mass="1.015" contype="0"/>
            <geom name="left_heel" type="sphere" size="0.03" pos="-0.03 0 -0.04" mass="0.001"/>
            <geom name="left_toe" type="sphere" size="0.03" pos="0.17 0 -0.04" mass="0.001"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="neck" joint="neck" class="neck"/>
    <position name="right_shoulder" joint="right_shoulder" class="shoulder"/>
    <position name="right_elbow" joint="right_elbow" class="elbow"/>
    <position name="left_shoulder" joint="left_shoulder" class="shoulder"/>
    <position name="left_elbow" joint="left_elbow" class="elbow"/>
    <position name="right_hip" joint="right_hip" class="hip"/>
    <position name="right_knee" joint="right_knee" class="knee"/>
    <position name="right_ankle" joint="right_ankle" class="ankle"/>
    <position name="left_hip" joint="left_hip" class="hip"/>
    <position name="left_knee" joint="left_knee" class="knee"/>
    <position name="left_ankle" joint="left_ankle" class="ankle"/>
  </actuator>

  <!-- A fall: any contact between the ground (the world body's geoms) and one of these bodies. -->
  <sensor>
    <contact name="fall_torso" body1="torso" body2="world" data="found" num="1"/>
    <contact name="fall_head" body1="head" body2="world" data="found" num="1"/>
    <contact name="fall_right_thigh" body1="right_thigh" body2="world" data="found" num="1"/>
    <contact name="fall_left_thigh" body1="left_thigh" body2="world" data="found" num="1"/>
    <contact name="fall_right_upper_arm" body1="right_upper_arm" body2="world" data="found" num="1"/>
    <contact name="fall_left_upper_arm" body1="left_upper_arm" body2="world" data="found" num="1"/>
    <contact name="fall_right_forearm" body1="right_forearm" body2="world" data="found" num="1"/>
    <contact name="fall_left_forearm" body1="left_forearm" body2="world" data="found" num="1"/>
  </sensor>
</mujoco>
