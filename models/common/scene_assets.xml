<!-- What the scenes share: the render settings, the sky, the floor's texture and material and
     the key light. Each scene includes this file and adds its own floor geom, props and
     cameras. -->
<mujoco model="scene_assets">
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
  </asset>

  <worldbody>
    <light pos="0.5 -1.5 2.5" dir="-0.2 0.6 -1" diffuse=".6 .6 .6" castshadow="true"/>
  </worldbody>
</mujoco>
