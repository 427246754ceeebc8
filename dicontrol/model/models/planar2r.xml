<!-- planar2r: two revolute joints about the world y axis, moving in the vertical
     x-z plane under gravity. Single source of truth: MuJoCo simulates this file
     and Pinocchio reads it (buildModelFromMJCF). Units: SI.
     Link 1: 0.5 m, 3.0 kg; link 2: 0.4 m, 2.0 kg (aluminium-tube arm scale).
     armature: reflected rotor inertia of a 100:1 geared motor (kg m^2);
     damping / frictionloss: gearbox viscous (N m s/rad) and Coulomb (N m) friction.
     The actuator is a torque source with a first-order lag (dyntype=filter,
     time constant in s) and a torque limit (forcerange, N m). -->
<mujoco model="planar2r">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0005" gravity="0 0 -9.81" integrator="implicitfast"/>
  <default>
    <joint type="hinge" axis="0 1 0" armature="0.02" damping="0.3" frictionloss="0.4"/>
    <geom type="capsule" size="0.03" contype="0" conaffinity="0"/>
  </default>
  <worldbody>
    <body name="link1" pos="0 0 1.0">
      <joint name="j1"/>
      <inertial pos="0.25 0 0" mass="3.0" diaginertia="0.002 0.065 0.065"/>
      <geom fromto="0 0 0 0.5 0 0"/>
      <body name="link2" pos="0.5 0 0">
        <joint name="j2"/>
        <inertial pos="0.2 0 0" mass="2.0" diaginertia="0.001 0.028 0.028"/>
        <geom fromto="0 0 0 0.4 0 0"/>
        <site name="ee" pos="0.4 0 0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <general name="m1" joint="j1" dyntype="filter" dynprm="0.002" gainprm="1" biasprm="0 0 0" forcerange="-80 80"/>
    <general name="m2" joint="j2" dyntype="filter" dynprm="0.002" gainprm="1" biasprm="0 0 0" forcerange="-50 50"/>
  </actuator>
</mujoco>
