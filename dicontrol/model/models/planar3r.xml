<!-- planar3r: three revolute joints about the world y axis in the vertical x-z
     plane under gravity; task (x, z, phi) with phi the end-effector angle about y,
     the extra coordinate that makes the Jacobian square (paper, end of sec. 4).
     Single source of truth for MuJoCo and Pinocchio. Units: SI.
     Links: 0.5 m / 3.0 kg, 0.4 m / 2.0 kg, 0.2 m / 1.0 kg.
     armature, damping, frictionloss and the actuator as in planar2r.xml. -->
<mujoco model="planar3r">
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
        <body name="link3" pos="0.4 0 0">
          <joint name="j3"/>
          <inertial pos="0.1 0 0" mass="1.0" diaginertia="0.0005 0.0035 0.0035"/>
          <geom fromto="0 0 0 0.2 0 0"/>
          <site name="ee" pos="0.2 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <general name="m1" joint="j1" dyntype="filter" dynprm="0.002" gainprm="1" biasprm="0 0 0" forcerange="-80 80"/>
    <general name="m2" joint="j2" dyntype="filter" dynprm="0.002" gainprm="1" biasprm="0 0 0" forcerange="-50 50"/>
    <general name="m3" joint="j3" dyntype="filter" dynprm="0.002" gainprm="1" biasprm="0 0 0" forcerange="-20 20"/>
  </actuator>
</mujoco>
