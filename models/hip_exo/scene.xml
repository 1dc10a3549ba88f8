<!-- The hip exoskeleton on its test stand: the pelvis fixed to the stand's arm, with the
     housing of the exoskeleton's hip servo and the site `right_hip` where
     exo.sim.domains.hip_exo attaches the leg of ../leg/leg.xml with MjSpec.attach (its bodies,
     joints, actuators, sensors and keyframes prefixed `right_`, as the treadmill's right leg),
     the floor, the stand, lights and cameras around it. The domain sets the pelvis, the post
     and the arm to the subject's hip height and removes the foot's heel and toe capsules:
     nothing collides here. Alone, the file is the stand without its leg. -->
<mujoco model="hip_exo_scene">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="1e-4" integrator="implicitfast">
    <flag autoreset="disable"/>  <!-- a diverging run ends as diverged, not silently reset -->
  </option>

  <include file="../common/materials.xml"/>
  <include file="../common/scene_assets.xml"/>

  <statistic center="0.05 0 0.55" extent="1.1"/>

  <default>
    <default class="stand">
      <geom contype="0" conaffinity="0" group="1"/>
    </default>
  </default>

  <asset>
    <material name="stand" rgba=".45 .47 .5 1"/>
  </asset>

  <worldbody>
    <geom name="floor" type="plane" size="2 2 .05" material="floor" contype="0" conaffinity="0"/>
    <geom name="stand_post" type="box" size=".03 .03 .53" pos="-.25 .12 .53" material="stand"
          contype="0" conaffinity="0"/>
    <geom name="stand_arm" type="box" size=".14 .025 .025" pos="-.13 .12 1.03" material="stand"
          contype="0" conaffinity="0"/>
    <geom name="stand_base" type="box" size=".25 .25 .015" pos="-.25 .12 .015" material="stand"
          contype="0" conaffinity="0"/>
    <!-- the pelvis, fixed to the stand's arm at the subject's hip height -->
    <body name="pelvis" pos="0 0 0.97" childclass="stand">
      <inertial pos="0 0 0.08" mass="10" diaginertia="0.1 0.1 0.1"/>
      <geom name="pelvis" type="capsule" size=".085" fromto="-.01 -.02 .07 -.01 .2 .07"
            material="skin"/>
      <geom name="right_exo_housing" type="cylinder" size=".075 .035" pos="0 -.1 0"
            quat="0.7071068 0.7071068 0 0" material="exo"/>
      <geom name="right_exo_housing_cap" type="cylinder" size=".03 .037" pos="0 -.1 0"
            quat="0.7071068 0.7071068 0 0" material="accent"/>
      <!-- the hip: where the leg attaches -->
      <site name="right_hip" pos="0 0 0" size=".01"/>
    </body>
    <camera name="side" pos="0.1 -2.9 0.6" xyaxes="1 0 0 0 0 1" fovy="30"/>
    <!-- aimed at (0.05, 0.05, 0.55): the pelvis, the hip and the foot in frame -->
    <camera name="front_quarter" pos="1.6 -1.8 1.15" xyaxes="0.767 0.642 0 -0.155 0.185 0.97" fovy="40"/>
  </worldbody>
</mujoco>
