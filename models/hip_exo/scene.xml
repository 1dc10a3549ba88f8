<!-- The hip exoskeleton on its test stand: floor, stand, lights and cameras around the leg. -->
<mujoco model="hip_exo_scene">
  <include file="hip_exo.xml"/>

  <statistic center="0.05 0 0.55" extent="1.1"/>

  <visual>
    <global offwidth="1920" offheight="1080" azimuth="90" elevation="-10"/>
    <headlight ambient=".35 .35 .35" diffuse=".5 .5 .5"/>
    <quality shadowsize="1024"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1=".32 .38 .46" rgb2=".05 .06 .08"
             width="512" height="3072"/>
    <texture name="grid" type="2d" builtin="checker" rgb1=".25 .28 .32" rgb2=".2 .22 .26"
             width="512" height="512" mark="edge" markrgb=".4 .4 .4"/>
    <material name="floor" texture="grid" texrepeat="8 8"/>
    <material name="stand" rgba=".45 .47 .5 1"/>
  </asset>

  <worldbody>
    <light pos="0.5 -1.5 2.5" dir="-0.2 0.6 -1" diffuse=".6 .6 .6" castshadow="true"/>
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
