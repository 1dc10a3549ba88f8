<!--
  A human leg in the hip exoskeleton (sagittal plane), hung by its pelvis from a fixed mount:
  the one leg of every model. Its domains attach the subtree of the body `thigh`, with the
  actuators, sensors and keyframes on it, with MjSpec.attach (exo.sim.domains.parts.attach_leg):
  the hip-exo domain once at its stand's pelvis (models/hip_exo/scene.xml), prefixed `right_`;
  the treadmill domain twice at its walker's pelvis, prefixed `left_` and `right_`. Alone, the
  file is the leg hung from a fixed mount.

  Joints (all angles in radians, positive as in clinical gait data):
    hip    thigh relative to pelvis, flexion positive        (the exoskeleton's hydraulic servo)
    knee   shank relative to thigh, flexion positive          (the wearer: see below)
    ankle  foot relative to shank, dorsiflexion positive      (the wearer: see below)

  The wearer's knee and ankle follow the gait through position servos (`knee`, `ankle`): the
  stiff servos of a kinematic wearer, or a person's joint impedance (stiffness and damping
  about the reference, exo.physics.leg.scale sets them) with the normative joint moments as
  feedforward through the motors `wearer_knee` and `wearer_ankle`; `wearer_hip` is the
  wearer's own hip moment.

  The numbers here are those of a 1.75 m, 75 kg subject from Winter's tables (see
  exo/physics/anthropometry.py). exo.physics.leg.scale rescales every segment, mass and inertia
  for the subject of a scenario through MjSpec, and exo.sim.domains.parts.configure_hips
  rewrites the hydraulic actuator from the scenario's hydraulics (its parameters go into the
  actuator's user data, actuator_user, sized by exo.physics.actuator.NUSER).

  The exoskeleton's link and cuff are parts of the thigh (rigid cuffs); with compliant cuffs
  exo.sim.domains.cuffs moves the link to its own hinge `exo_hip` on the pelvis, the servo and
  its angle sensors with it, and straps the cuff to the thigh. The exoskeleton's link is on
  the leg's -y side (a right leg); the treadmill mirrors it for the left. The sole's four
  spheres under the foot (heel, medial and lateral forefoot, toe; class `sole`) are its
  contacts on the treadmill's belt; the test stand holds the foot clear of the floor and
  removes them.
-->
<mujoco model="leg">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="1e-4" integrator="implicitfast">
    <flag autoreset="disable"/>  <!-- a diverging run ends as diverged, not silently reset -->
  </option>

  <include file="../common/materials.xml"/>

  <default>
    <default class="leg">
      <geom contype="0" conaffinity="0" group="1"/>
      <joint type="hinge" limited="true"/>
      <default class="human">
        <geom material="skin"/>
      </default>
      <default class="exo">
        <geom material="exo"/>
      </default>
      <!-- the sole's contact spheres: a heel pad and shoe midsole whose force rises from zero
           with penetration (solimp: impedance from ~0 to 0.95 over 30 mm, power 2, turning at
           7.5 mm; docs/physics.md, the treadmill's feet); priority 1 over the belt, so these
           parameters are the contact's; only they collide (contype 1, against the belt's
           conaffinity 1) -->
      <default class="sole">
        <geom type="sphere" size=".02" contype="1" conaffinity="0" condim="3" priority="1"
              friction="0.8 0.005 0.0001" solref="0.08 1" solimp="0.001 0.95 0.03 0.25 2"
              material="sole"/>
      </default>
      <default class="wearer_servo">
        <position dampratio="1" inheritrange="1"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="sole" rgba=".25 .25 .25 1"/>
  </asset>

  <worldbody>
    <body name="pelvis" pos="0 0 0.97" childclass="leg">
      <inertial pos="0 0 0.08" mass="10" diaginertia="0.1 0.1 0.1"/>
      <geom name="pelvis" class="human" type="capsule" size=".085" fromto="-.01 -.02 .07 -.01 .2 .07"/>
      <geom name="exo_housing" class="exo" type="cylinder" size=".075 .035" pos="0 -.1 0"
            quat="0.7071068 0.7071068 0 0"/>
      <geom name="exo_housing_cap" type="cylinder" size=".03 .037" pos="0 -.1 0"
            quat="0.7071068 0.7071068 0 0" material="accent"/>
      <body name="thigh" childclass="leg">
        <joint name="hip" axis="0 -1 0" range="-0.524 2.094" damping="3.06"/>
        <inertial pos="0 0 -0.1856" mass="7.5" diaginertia="0.14384 0.14384 0.0138"/>
        <geom name="thigh" class="human" type="capsule" size=".065" fromto="0 0 -.02 0 0 -.41"/>
        <body name="exo_link" pos="0 -.1 0">
          <inertial pos="0 0 -0.19" mass="1.5" diaginertia="0.02 0.02 0.001"/>
          <geom name="exo_link" class="exo" type="box" size=".018 .012 .17" pos="0 0 -.19"/>
        </body>
        <body name="exo_cuff" pos="0 0 -0.26">
          <inertial pos="0 0 0" mass="0.5" diaginertia="0.002 0.002 0.003"/>
          <geom name="exo_cuff" class="exo" type="cylinder" size=".08 .04" rgba=".18 .2 .24 .85"/>
        </body>
        <body name="shank" pos="0 0 -0.4287">
          <joint name="knee" axis="0 1 0" range="-0.087 2.443"/>
          <inertial pos="0 0 -0.1864" mass="3.487" diaginertia="0.05895 0.05895 0.0058"/>
          <geom name="shank" class="human" type="capsule" size=".05" fromto="0 0 -.01 0 0 -.42"/>
          <body name="foot" pos="0 0 -0.4305">
            <joint name="ankle" axis="0 -1 0" range="-0.524 0.524"/>
            <inertial pos="0.1286 0 -0.0341" mass="1.088" diaginertia="0.01736 0.01736 0.0015"/>
            <geom name="foot" class="human" type="box" size=".133 .045 .034" pos=".08 0 -.034"/>
            <geom name="heel" class="sole" size=".025" pos="-.03 0 -.0433"/>
            <geom name="forefoot_medial" class="sole" pos=".15 .03 -.0483"/>
            <geom name="forefoot_lateral" class="sole" pos=".13 -.03 -.0483"/>
            <geom name="toe" class="sole" size=".015" pos=".19 .015 -.0533"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- the exoskeleton's rotary hydraulic servo: activation P_L (Pa), force Omega1*R*P_L -->
    <general name="hip" joint="hip" dyntype="user" gaintype="fixed" gainprm="1.44e-5"
             biastype="none" ctrlrange="-10 10" actrange="-1.02e7 5e6"/>
    <!-- the wearer: knee and ankle follow the gait through position servos, stiff or human -->
    <position name="knee" class="wearer_servo" joint="knee" kp="10000"/>
    <position name="ankle" class="wearer_servo" joint="ankle" kp="2000"/>
    <!-- the human wearer's normative knee and ankle moments (N m, as the angles) -->
    <motor name="wearer_knee" joint="knee" ctrlrange="-300 300"/>
    <motor name="wearer_ankle" joint="ankle" ctrlrange="-300 300"/>
    <!-- the wearer's own hip torque (N m, flexion positive), a disturbance to the exo -->
    <motor name="wearer_hip" joint="hip" ctrlrange="-300 300"/>
  </actuator>

  <sensor>
    <jointpos name="hip_angle" joint="hip"/>
    <jointvel name="hip_velocity" joint="hip"/>
    <actuatorfrc name="hip_torque" actuator="hip"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 0 0"/>  <!-- standing: the pose the leg is built and read in -->
    <key name="heel_strike" qpos="0.410 0.007 0.035"/>
    <key name="seated" qpos="1.396 1.571 0.175"/>
  </keyframe>
</mujoco>
