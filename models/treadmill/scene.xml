<!-- The gait trainer: a treadmill whose belt moves under the walker (treadmill.xml; its
     legs are attached by exo.sim.domains.treadmill), its frame, lights and cameras. The belt is
     a static box whose surface moves (geom surfacevel), so it adds no degree of freedom; the
     stripes on it are mocap bodies that only the video moves. -->
<mujoco model="treadmill_scene">
  <include file="treadmill.xml"/>
  <include file="../common/scene_assets.xml"/>

  <statistic center="0 0 0.6" extent="1.4"/>

  <asset>
    <material name="belt" rgba=".12 .12 .13 1"/>
    <material name="stripe" rgba=".55 .55 .5 1"/>
    <material name="frame" rgba=".45 .47 .5 1"/>
  </asset>

  <worldbody>
    <geom name="floor" type="plane" size="3 3 .05" pos="0 0 -.12" material="floor" contype="0"
          conaffinity="0"/>
    <!-- the belt: top surface at z = 0; exo.sim.domains.treadmill sets its surfacevel (-v 0 0).
         0.2 m deep, so that a sole sphere sunk in (a few cm, as the walker lands at t = 0)
         meets the top face, never the bottom one, which would pull the foot down -->
    <geom name="belt" type="box" size=".8 .3 .1" pos="0 0 -.1" material="belt" contype="0"
          conaffinity="1" condim="3" friction="1 0.005 0.0001" surfacevel="-1.3 0 0"/>
    <geom name="deck" type="box" size=".85 .36 .05" pos="0 0 -.07" material="frame" contype="0"
          conaffinity="0"/>
    <geom name="frame_post" type="box" size=".04 .04 .75" pos="-.45 .45 .63" material="frame"
          contype="0" conaffinity="0"/>
    <geom name="frame_arm" type="box" size=".3 .03 .03" pos="-.2 .45 1.35" material="frame"
          contype="0" conaffinity="0"/>
    <body name="stripe_0" mocap="true" pos="-0.7 0 0.001"><geom class="stripe"/></body>
    <body name="stripe_1" mocap="true" pos="-0.35 0 0.001"><geom class="stripe"/></body>
    <body name="stripe_2" mocap="true" pos="0 0 0.001"><geom class="stripe"/></body>
    <body name="stripe_3" mocap="true" pos="0.35 0 0.001"><geom class="stripe"/></body>
    <body name="stripe_4" mocap="true" pos="0.7 0 0.001"><geom class="stripe"/></body>
    <camera name="side" pos="0.1 -3.3 0.75" xyaxes="1 0 0 0 0 1" fovy="35"/>
    <!-- aimed at (0, 0, 0.75): the torso, the pelvis, both legs and the belt in frame -->
    <camera name="front_quarter" pos="2.4 -2.6 1.5" xyaxes="0.735 0.678 0 -0.141 0.152 0.978" fovy="40"/>
  </worldbody>

  <default>
    <default class="stripe">
      <geom type="box" size=".02 .29 .001" material="stripe" contype="0" conaffinity="0"/>
    </default>
  </default>
</mujoco>
