<!--
  The source paper's test bench: the rotary hydraulic servo on a fixed inertia, no gravity.
  A single hinge carries a rotor of inertia J = 0.06 kg m^2 about its axis; the joint damping
  is the piston friction b*R^2 = 850 * 0.06^2 = 3.06 N m s/rad.

  The hip actuator is a user-dynamics actuator whose activation is the load pressure P_L.
  exo.sim.domains.bench rewrites it from the scenario (exo.physics.actuator.configure: the
  hydraulic parameters into the actuator's user data, actuator_user, sized by
  exo.physics.actuator.NUSER; its gain and ranges), and the joint damping, the rotor inertia
  and the sensors' delay; the values here are the paper's Table 1.
-->
<mujoco model="paper_bench">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="1e-4" gravity="0 0 0" integrator="Euler">
    <flag autoreset="disable"/>  <!-- a diverging run ends as diverged, not silently reset -->
  </option>

  <visual>
    <global offwidth="1280" offheight="720"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1=".2 .3 .4" rgb2=".1 .15 .2"
             width="512" height="512"/>
    <material name="grid" texture="grid" texrepeat="4 4" reflectance=".1"/>
    <texture name="sky" type="skybox" builtin="gradient" rgb1=".32 .38 .46" rgb2=".05 .06 .08"
             width="512" height="3072"/>
    <material name="steel" rgba=".6 .62 .66 1"/>
    <material name="pointer" rgba=".85 .35 .1 1"/>
  </asset>

  <worldbody>
    <light pos="0 -1.5 1.5" dir="0 1 -1" diffuse=".8 .8 .8"/>
    <geom name="floor" type="plane" size="1 1 .05" pos="0 0 -0.4" material="grid"/>
    <camera name="side" pos="0 -1.3 0" xyaxes="1 0 0 0 0 1" fovy="30"/>
    <body name="rotor">
      <joint name="hip" type="hinge" axis="0 -1 0" damping="3.06"/>
      <inertial pos="0 0 0" mass="5" diaginertia="0.06 0.06 0.06"/>
      <geom type="cylinder" size=".12 .03" quat="0.7071068 0.7071068 0 0" material="steel"/>
      <geom type="box" size=".02 .035 .13" pos="0 0 -.13" material="pointer"/>
    </body>
  </worldbody>

  <actuator>
    <general name="hip" joint="hip" dyntype="user" gaintype="fixed" gainprm="1.44e-5"
             biastype="none" ctrlrange="-10 10" actrange="-1.02e7 5e6"/>
  </actuator>

  <sensor>
    <jointpos name="hip_angle" joint="hip"/>
    <jointvel name="hip_velocity" joint="hip"/>
    <actuatorfrc name="hip_torque" actuator="hip"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0"/>
  </keyframe>
</mujoco>
