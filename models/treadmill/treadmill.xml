<!--
  The walker of the gait trainer (sagittal plane), in the style of the Lokomat: the trainer
  holds the pelvis over the belt on a vertical guide, by springs and dampers fore-aft and in
  pitch (the actuators `pelvis_fore_aft` and `pelvis_pitch`), and a body-weight-support
  harness pulls it up. This file is the pelvis alone, with the housings of
  the exoskeleton's two hip servos and the sites `left_hip` and `right_hip` where
  exo.sim.domains.treadmill attaches the leg of ../leg/leg.xml twice with MjSpec.attach (its
  bodies, joints, actuators and sensors prefixed `left_` and `right_`).

  Joints: the pelvis slide (m, up positive, 0 with the legs straight and the soles on the belt),
  its fore-aft slide (m, forwards positive) and its pitch (rad, leaning forwards positive), each
  with stops; each leg brings its hip, knee and ankle (../leg/leg.xml).

  The numbers are those of a 1.75 m, 75 kg subject from Winter's tables; exo.sim.domains.treadmill
  rescales the legs, the hips' spacing, the head-arms-trunk on the pelvis (its mass, the
  centre's height and the inertia), the feet's contact capsules, the harness, the belt speed
  and the hydraulic actuators from the scenario through MjSpec, and adds each foot's
  ground-reaction sensor against the scene's belt.
-->
<mujoco model="treadmill">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="1e-4" integrator="implicitfast">
    <flag autoreset="disable"/>  <!-- a diverging run ends as diverged, not silently reset -->
  </option>

  <include file="../common/materials.xml"/>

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
    </default>
  </default>

  <asset>
    <material name="trunk" rgba=".85 .68 .56 .35"/>
  </asset>

  <worldbody>
    <body name="pelvis" pos="0 0 0.927" childclass="walker">
      <!-- the trainer's guide: 0.35 m of travel below standing height, 0.1 m above -->
      <joint name="pelvis" type="slide" axis="0 0 1" range="-0.35 0.1"/>
      <!-- the trainer's fore-aft and pitch hold: 0.2 m and 0.5 rad to the stops -->
      <joint name="pelvis_fore_aft" type="slide" axis="1 0 0" range="-0.2 0.2"/>
      <joint name="pelvis_pitch" type="hinge" axis="0 1 0" range="-0.5 0.5"/>
      <!-- head, arms and trunk: 0.678 of 75 kg, its centre 0.3 m over the hips; the trunk's
           sagittal inertia about that centre, from its 0.53 m length (Winter: radius of gyration
           0.496 of it about the centre; 50.85 kg * (0.26 m)^2) -->
      <inertial pos="0 0 0.3" mass="50.85" diaginertia="3.5 3.5 0.5"/>
      <geom name="pelvis" class="human" type="capsule" size=".085" fromto="-.01 -.12 .07 -.01 .12 .07"/>
      <geom name="trunk" type="capsule" size=".13" fromto="-.01 0 .16 -.01 0 .55" material="trunk"/>
      <site name="pelvis" pos="0 0 0" size=".01"/>
      <geom name="left_exo_housing" class="exo" type="cylinder" size=".075 .035" pos="0 0.19 0"
            quat="0.7071068 0.7071068 0 0"/>
      <geom name="right_exo_housing" class="exo" type="cylinder" size=".075 .035" pos="0 -0.19 0"
            quat="0.7071068 0.7071068 0 0"/>
      <!-- the hips, 9 cm either side of the pelvis: where the legs attach -->
      <site name="left_hip" pos="0 0.09 0" size=".01"/>
      <site name="right_hip" pos="0 -0.09 0" size=".01"/>
    </body>
  </worldbody>

  <actuator>
    <!-- the body-weight-support harness on the pelvis guide: its force is its bias,
         biasprm = (F + k*z0, -k, -c): a constant F, or a cable of stiffness k and damping c -->
    <general name="harness" joint="pelvis" gainprm="0" biastype="affine" biasprm="220.65 0 0"
             ctrllimited="true" ctrlrange="0 1"/>
    <!-- the trainer's springs and dampers on the pelvis (biasprm = (0, -k, -c)) -->
    <general name="pelvis_fore_aft" joint="pelvis_fore_aft" gainprm="0" biastype="affine"
             biasprm="0 -2e4 -2e3" ctrllimited="true" ctrlrange="0 1"/>
    <general name="pelvis_pitch" joint="pelvis_pitch" gainprm="0" biastype="affine"
             biasprm="0 -5e3 -300" ctrllimited="true" ctrlrange="0 1"/>
  </actuator>

  <sensor>
    <framepos name="pelvis_height" objtype="site" objname="pelvis"/>
    <jointpos name="pelvis_fore_aft" joint="pelvis_fore_aft"/>
    <jointpos name="pelvis_pitch" joint="pelvis_pitch"/>
    <actuatorfrc name="trainer_force" actuator="pelvis_fore_aft"/>
    <actuatorfrc name="trainer_moment" actuator="pelvis_pitch"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 0 0"/>  <!-- standing: legs straight, soles on the belt -->
  </keyframe>
</mujoco>
