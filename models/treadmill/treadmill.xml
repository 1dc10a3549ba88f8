<!--
  A person in a hip exoskeleton walking on a treadmill in a gait trainer (sagittal plane),
  in the style of the Lokomat: the trainer holds the pelvis over the belt on a vertical guide
  (no fore-aft motion, no pitch) and a body-weight-support harness pulls it up.

  Joints (radians; positive as in clinical gait data), for each of the left_ and right_ leg:
    hip    thigh relative to pelvis, flexion positive     (the exoskeleton's hydraulic servo)
    knee   shank relative to thigh, flexion positive       (the wearer: a stiff position servo)
    ankle  foot relative to shank, dorsiflexion positive   (the wearer: a position servo)
  and the pelvis slide (m, up positive, 0 with the legs straight and the soles on the belt).

  The numbers are those of a 1.75 m, 75 kg subject from Winter's tables; exo.sim.domains.treadmill
  rescales every segment, the head-arms-trunk mass on the pelvis, the feet's contact capsules,
  the harness, the belt speed and the hydraulic actuators from the scenario through MjSpec.
  Only the heel and toe capsules of the feet collide, with the belt (contype 1 against its
  conaffinity 1); nothing else collides.
-->
<mujoco model="treadmill">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="1e-4" integrator="implicitfast">
    <flag autoreset="disable"/>  <!-- a diverging run ends as diverged, not silently reset -->
  </option>
  <size nuser_actuator="18"/>

  <default>
    <default class="walker">
      <geom contype="0" conaffinity="0" group="1"/>
      <joint type="hinge" limited="true"/>
      <default class="human">
        <geom material="skin"/>
      </default>
      <default class="exo">
        <geom material="exo"/>
      </default>
      <!-- the feet's contact capsules: stiff under the ball of the foot, a damped heel pad -->
      <default class="toe">
        <geom type="capsule" size=".02" contype="1" conaffinity="0" condim="3"
              friction="1 0.005 0.0001" solref="0.01 1" solimp="0.9 0.95 0.001" material="sole"/>
      </default>
      <default class="heel">
        <geom type="capsule" size=".02" contype="1" conaffinity="0" condim="3"
              friction="1 0.005 0.0001" solref="0.03 2" solimp="0.9 0.95 0.001" material="sole"/>
      </default>
      <default class="wearer_servo">
        <position dampratio="1" inheritrange="1"/>
      </default>
      <default class="wearer_ankle">
        <position dampratio="3" inheritrange="1"/>  <!-- at 1 the ankle bounces the pelvis -->
      </default>
    </default>
  </default>

  <asset>
    <material name="skin" rgba=".85 .68 .56 1"/>
    <material name="trunk" rgba=".85 .68 .56 .35"/>
    <material name="exo" rgba=".18 .2 .24 1" specular=".6" shininess=".6"/>
    <material name="accent" rgba=".9 .45 .1 1"/>
    <material name="sole" rgba=".25 .25 .25 1"/>
  </asset>

  <worldbody>
    <body name="pelvis" pos="0 0 0.927" childclass="walker">
      <!-- the trainer's guide: 0.35 m of travel below standing height, 0.1 m above -->
      <joint name="pelvis" type="slide" axis="0 0 1" range="-0.35 0.1"/>
      <!-- head, arms and trunk: 0.678 of 75 kg; the pelvis cannot rotate, its inertia is moot -->
      <inertial pos="0 0 0.3" mass="50.85" diaginertia="3 3 0.5"/>
      <geom name="pelvis" class="human" type="capsule" size=".085" fromto="-.01 -.12 .07 -.01 .12 .07"/>
      <geom name="trunk" type="capsule" size=".13" fromto="-.01 0 .16 -.01 0 .55" material="trunk"/>
      <site name="pelvis" pos="0 0 0" size=".01"/>
      <geom name="left_exo_housing" class="exo" type="cylinder" size=".075 .035" pos="0 0.19 0"
            quat="0.7071068 0.7071068 0 0"/>
      <body name="left_exo_link" pos="0 0.09 0">
        <joint name="left_hip" axis="0 -1 0" range="-0.524 2.094" damping="3.06" armature="0.005"/>
        <inertial pos="0 0 -0.19" mass="1.5" diaginertia="0.02 0.02 0.001"/>
        <geom name="left_exo_link" class="exo" type="box" size=".018 .012 .17" pos="0 0.1 -.19"/>
        <body name="left_exo_cuff" pos="0 0 -0.26">
          <inertial pos="0 0 0" mass="0.5" diaginertia="0.002 0.002 0.003"/>
          <geom name="left_exo_cuff" class="exo" type="cylinder" size=".08 .04" rgba=".18 .2 .24 .85"/>
        </body>
        <body name="left_thigh" pos="0 0 0">
          <inertial pos="0 0 -0.1856" mass="7.5" diaginertia="0.14384 0.14384 0.0138"/>
          <geom name="left_thigh" class="human" type="capsule" size=".065" fromto="0 0 -.02 0 0 -.41"/>
          <site name="left_hip" pos="0 0 0" size=".01"/>
          <body name="left_shank" pos="0 0 -0.4287">
            <joint name="left_knee" axis="0 1 0" range="-0.087 2.443"/>
            <inertial pos="0 0 -0.1864" mass="3.487" diaginertia="0.05895 0.05895 0.0058"/>
            <geom name="left_shank" class="human" type="capsule" size=".05" fromto="0 0 -.01 0 0 -.42"/>
            <body name="left_foot" pos="0 0 -0.4305">
              <joint name="left_ankle" axis="0 -1 0" range="-0.524 0.524"/>
              <inertial pos="0.1286 0 -0.0341" mass="1.088" diaginertia="0.01736 0.01736 0.0015"/>
              <geom name="left_foot" class="human" type="box" size=".133 .045 .034" pos=".08 0 -.034"/>
              <geom name="left_heel" class="heel" fromto="-.03 -.035 -.0483 -.03 .035 -.0483"/>
              <geom name="left_toe" class="toe" fromto=".17 -.04 -.0483 .17 .04 -.0483"/>
            </body>
          </body>
        </body>
      </body>
      <geom name="right_exo_housing" class="exo" type="cylinder" size=".075 .035" pos="0 -0.19 0"
            quat="0.7071068 0.7071068 0 0"/>
      <body name="right_exo_link" pos="0 -0.09 0">
        <joint name="right_hip" axis="0 -1 0" range="-0.524 2.094" damping="3.06" armature="0.005"/>
        <inertial pos="0 0 -0.19" mass="1.5" diaginertia="0.02 0.02 0.001"/>
        <geom name="right_exo_link" class="exo" type="box" size=".018 .012 .17" pos="0 -0.1 -.19"/>
        <body name="right_exo_cuff" pos="0 0 -0.26">
          <inertial pos="0 0 0" mass="0.5" diaginertia="0.002 0.002 0.003"/>
          <geom name="right_exo_cuff" class="exo" type="cylinder" size=".08 .04" rgba=".18 .2 .24 .85"/>
        </body>
        <body name="right_thigh" pos="0 0 0">
          <inertial pos="0 0 -0.1856" mass="7.5" diaginertia="0.14384 0.14384 0.0138"/>
          <geom name="right_thigh" class="human" type="capsule" size=".065" fromto="0 0 -.02 0 0 -.41"/>
          <site name="right_hip" pos="0 0 0" size=".01"/>
          <body name="right_shank" pos="0 0 -0.4287">
            <joint name="right_knee" axis="0 1 0" range="-0.087 2.443"/>
            <inertial pos="0 0 -0.1864" mass="3.487" diaginertia="0.05895 0.05895 0.0058"/>
            <geom name="right_shank" class="human" type="capsule" size=".05" fromto="0 0 -.01 0 0 -.42"/>
            <body name="right_foot" pos="0 0 -0.4305">
              <joint name="right_ankle" axis="0 -1 0" range="-0.524 0.524"/>
              <inertial pos="0.1286 0 -0.0341" mass="1.088" diaginertia="0.01736 0.01736 0.0015"/>
              <geom name="right_foot" class="human" type="box" size=".133 .045 .034" pos=".08 0 -.034"/>
              <geom name="right_heel" class="heel" fromto="-.03 -.035 -.0483 -.03 .035 -.0483"/>
              <geom name="right_toe" class="toe" fromto=".17 -.04 -.0483 .17 .04 -.0483"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- the body-weight-support harness on the pelvis guide: its force is its bias,
         biasprm = (F + k*z0, -k, -c): a constant F, or a cable of stiffness k and damping c -->
    <general name="harness" joint="pelvis" gainprm="0" biastype="affine" biasprm="220.65 0 0"
             ctrllimited="true" ctrlrange="0 1"/>
    <!-- the exoskeleton's rotary hydraulic servos: activation P_L (Pa), force Omega1*R*P_L -->
    <general name="left_hip" joint="left_hip" dyntype="user" gaintype="fixed" gainprm="1.44e-5"
             biastype="none" ctrlrange="-10 10" actrange="-1.02e7 5e6"/>
    <general name="right_hip" joint="right_hip" dyntype="user" gaintype="fixed" gainprm="1.44e-5"
             biastype="none" ctrlrange="-10 10" actrange="-1.02e7 5e6"/>
    <!-- the wearer: knees and ankles follow the gait through position servos -->
    <position name="left_knee" class="wearer_servo" joint="left_knee" kp="10000"/>
    <position name="left_ankle" class="wearer_ankle" joint="left_ankle" kp="2000"/>
    <position name="right_knee" class="wearer_servo" joint="right_knee" kp="10000"/>
    <position name="right_ankle" class="wearer_ankle" joint="right_ankle" kp="2000"/>
    <!-- the wearer's own hip torques (N m, flexion positive), disturbances to the exo -->
    <motor name="left_wearer_hip" joint="left_hip" ctrlrange="-300 300"/>
    <motor name="right_wearer_hip" joint="right_hip" ctrlrange="-300 300"/>
  </actuator>

  <sensor>
    <jointpos name="left_hip_angle" joint="left_hip"/>
    <jointvel name="left_hip_velocity" joint="left_hip"/>
    <actuatorfrc name="left_hip_torque" actuator="left_hip"/>
    <jointpos name="right_hip_angle" joint="right_hip"/>
    <jointvel name="right_hip_velocity" joint="right_hip"/>
    <actuatorfrc name="right_hip_torque" actuator="right_hip"/>
    <!-- the belt's net force on each foot, world frame (N): fore-aft x, lateral y, vertical z -->
    <contact name="left_grf" geom1="belt" subtree2="left_foot" data="force" reduce="netforce"/>
    <contact name="right_grf" geom1="belt" subtree2="right_foot" data="force" reduce="netforce"/>
    <framepos name="pelvis_height" objtype="site" objname="pelvis"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 0 0 0 0 0 0"/>  <!-- standing: legs straight, soles on the belt -->
  </keyframe>
</mujoco>
