<!-- The wearer's and the exoskeleton's materials, shared by the leg and the walker's pelvis. -->
<mujoco model="materials">
  <asset>
    <material name="skin" rgba=".85 .68 .56 1"/>
    <material name="exo" rgba=".18 .2 .24 1" specular=".6" shininess=".6"/>
    <material name="accent" rgba=".9 .45 .1 1"/>
  </asset>
</mujoco>
