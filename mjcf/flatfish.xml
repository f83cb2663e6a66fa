<!--
  auv-mj: flat-fish AUV with twin stern thrusters, planar (3-DOF) MuJoCo model.

  This file is a TEMPLATE: auv_mj/physics/model.py loads it with mujoco.MjSpec and writes every physical
  number from a vehicle parameter file (auv_mj/vehicles/*.toml), so the values below are only the
  defaults of the 185 kg vehicle. Frames and signs: docs/conventions.md (world z up, body x forward,
  y to port). Which hydrodynamic term comes from where: auv_mj/physics/_hydro.c (header comment).

  Degrees of freedom: slide x and slide y along the world axes, then the yaw hinge about z (the
  slides precede the hinge, so they stay world-fixed). The hull's centre of mass is on the hinge
  axis, so MuJoCo's mass matrix is diag(m, m, I_z + armature) and constant.
-->
<mujoco model="flatfish">
  <compiler angle="radian" autolimits="true"/>
  <!-- RK4 re-evaluates the passive callback at every stage: the elimination stays 4th order.
       No gravity: the hull is neutrally buoyant and the model is planar. -->
  <option timestep="0.01" integrator="RK4" gravity="0 0 0" density="1025" viscosity="0" wind="0 0 0">
    <!-- nothing collides and nothing is constrained (20 % faster); a diverged vehicle keeps its
         non-finite state instead of being reset, so the runner reports it -->
    <flag contact="disable" constraint="disable" autoreset="disable"/>
  </option>
  <!-- userdata[0:3]: body-frame disturbance (X, Y, N) added by the callback [N, N, N m] -->
  <size nuserdata="3"/>

  <custom>
    <!-- Parameters of the hydrodynamics callback; layout HYDRO_NUMERIC in auv_mj/physics/model.py. Must stay the first
         numeric field. Filled by auv_mj/physics/model.py. -->
    <numeric name="auv_mj_hydro" size="11"/>
  </custom>

  <visual>
    <global offwidth="1280" offheight="720" azimuth="120" elevation="-30"/>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/>
    <rgba haze="0.05 0.2 0.3 1"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.05 0.25 0.35" rgb2="0.08 0.3 0.4"
             width="512" height="512" mark="edge" markrgb="0.2 0.45 0.55"/>
    <material name="seabed" texture="grid" texrepeat="50 50" reflectance="0"/>
    <material name="hull" rgba="0.95 0.75 0.1 1"/>
    <material name="thruster" rgba="0.15 0.15 0.15 1"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 50" dir="0 0 -1" directional="true"/>
    <!-- visual only: no collisions anywhere in this model (contype = conaffinity = 0) -->
    <geom name="seabed" type="plane" size="500 500 0.1" pos="0 0 -10" material="seabed"
          contype="0" conaffinity="0"/>

    <body name="hull" pos="0 0 0">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <!-- armature = -N_rdot: the yaw added inertia, native and exact -->
      <joint name="yaw" type="hinge" axis="0 0 1" armature="30"/>
      <!-- rigid body: m, and I_z about the hinge (roll/pitch values are irrelevant in 3-DOF) -->
      <inertial pos="0 0 0" mass="185" diaginertia="10 40 50"/>
      <!-- the hull: visual shape AND the fluid-model ellipsoid. Its geometric virtual masses are
           overwritten after compilation with -X_udot, -Y_vdot (auv_mj/physics/model.py); fluidcoef = 0
           switches off MuJoCo's drag and lift, so the fluid model contributes only the
           velocity-dependent added-mass (Coriolis/Munk) terms. -->
      <geom name="hull" type="ellipsoid" size="1.0 0.4 0.15" material="hull" mass="0"
            contype="0" conaffinity="0" fluidshape="ellipsoid" fluidcoef="0 0 0 0 0"/>
      <geom name="nose_stripe" type="box" size="0.05 0.3 0.151" pos="0.6 0 0" rgba="0.1 0.1 0.1 1"
            mass="0" contype="0" conaffinity="0"/>
      <!-- chase view for RL and videos (physics.render(camera_id="tracking")): follows the hull's
           position with a fixed world orientation, from 4 m towards world -y and 5 m above, aimed at the hull -->
      <camera name="tracking" mode="trackcom" pos="0 -4 5" xyaxes="1 0 0 0 0.781 0.625" fovy="45"/>
      <site name="imu" pos="0 0 0" size="0.05"/>
      <site name="thruster_port" pos="-0.9 0.3 0" size="0.04"/>
      <site name="thruster_stbd" pos="-0.9 -0.3 0" size="0.04"/>
      <geom name="thruster_port" type="cylinder" size="0.07 0.12" pos="-0.9 0.3 0" zaxis="1 0 0"
            material="thruster" mass="0" contype="0" conaffinity="0"/>
      <geom name="thruster_stbd" type="cylinder" size="0.07 0.12" pos="-0.9 -0.3 0" zaxis="1 0 0"
            material="thruster" mass="0" contype="0" conaffinity="0"/>
    </body>
  </worldbody>

  <actuator>
    <!-- thrust along the site x axis (= body +x); ctrlrange = thrust limits = saturation [N].
         auv_mj/physics/model.py switches dyntype to filter (first-order lag) when a thruster time constant is
         given; plain filter, not filterexact, so that RK4 integrates the lag with the state. -->
    <general name="thruster_port" site="thruster_port" gear="1 0 0 0 0 0" ctrlrange="-150 150"/>
    <general name="thruster_stbd" site="thruster_stbd" gear="1 0 0 0 0 0" ctrlrange="-150 150"/>
  </actuator>

  <sensor>
    <framepos name="position" objtype="site" objname="imu"/>
    <jointpos name="heading" joint="yaw"/>
    <!-- (u, v, w) in the body frame -->
    <velocimeter name="body_velocity" site="imu"/>
    <!-- (p, q, r) in the body frame -->
    <gyro name="angular_velocity" site="imu"/>
    <actuatorfrc name="thrust_port" actuator="thruster_port"/>
    <actuatorfrc name="thrust_stbd" actuator="thruster_stbd"/>
  </sensor>
</mujoco>
