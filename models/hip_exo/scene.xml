<!-- The hip exoskeleton on its test stand: the leg (../leg/leg.xml) hung by its pelvis from
     the stand's arm, with the floor, the stand, lights and cameras around it.
     exo.sim.domains.hip_exo sets the pelvis, the post and the arm to the subject's hip height
     and removes the foot's heel and toe capsules: nothing collides here. -->
<mujoco model="hip_exo_scene">
  <include file="../leg/leg.xml"/>
  <include file="../common/scene_assets.xml"/>

  <statistic center="0.05 0 0.55" extent="1.1"/>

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
    <camera name="side" pos="0.1 -2.9 0.6" xyaxes="1 0 0 0 0 1" fovy="30"/>
    <camera name="front_quarter" pos="1.6 -1.8 1.0" xyaxes="0.75 0.66 0 -0.2 0.22 0.95" fovy="40"/>
  </worldbody>
</mujoco>
