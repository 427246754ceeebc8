<!-- grla: a 7-joint arm after the layout of the Sarcos GRLA (General Robotic
     Large Arm) of the paper's experiments: shoulder yaw (j1, about z), shoulder
     pitch (j2, about y), upper-arm roll (j3, about the upper-arm axis x), elbow
     pitch (j4, about y), then a roll-pitch-roll wrist (w1, w2, w3).  As in the
     paper the wrist is locked: the catalogue removes w1-w3 in both engines
     (held at 0), leaving 4 active joints and 4 agents.

     Dimensions and masses are not Sarcos data (none is published for the GRLA
     that we could find); they are chosen for a large hydraulic arm of about
     1.35 m reach from a pedestal, human-like proportions scaled by ~2:
     shoulder 1.0 m above the floor, upper arm 0.60 m / 18 kg, forearm 0.55 m /
     10 kg, wrist and tool 0.20 m / 6 kg (the tool site is 0.20 m past the wrist
     centre).  Link inertias are those of solid cylinders of radius 0.08 m
     (upper arm), 0.06 m (forearm) and a 6 kg wrist block.  Hydraulic actuators:
     small armature (0.05-0.2 kg m^2 reflected), viscous 2-5 N m s/rad and
     Coulomb 1-3 N m friction, torque limits 500/500/250/250 N m (gravity at
     full horizontal reach is about 220 N m at the shoulder), first-order lag
     2 ms as on the other robots.  Single source of truth for MuJoCo and
     Pinocchio.  Units: SI. -->
<mujoco model="grla">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0005" gravity="0 0 -9.81" integrator="implicitfast"/>
  <default>
    <joint type="hinge" armature="0.1" damping="3.0" frictionloss="2.0"/>
    <geom type="capsule" size="0.06" contype="0" conaffinity="0"/>
  </default>
  <worldbody>
    <body name="shoulder_base" pos="0 0 1.0">
      <joint name="j1" axis="0 0 1" armature="0.2" damping="5.0" frictionloss="3.0"/>
      <inertial pos="0 0 0" mass="8.0" diaginertia="0.06 0.06 0.04"/>
      <body name="shoulder" pos="0 0 0">
        <joint name="j2" axis="0 1 0" armature="0.2" damping="5.0" frictionloss="3.0"/>
        <inertial pos="0 0 0" mass="4.0" diaginertia="0.02 0.02 0.02"/>
        <body name="upper_arm" pos="0 0 0">
          <joint name="j3" axis="1 0 0"/>
          <!-- solid cylinder along x: I_xx = m r^2 / 2, I_yy = I_zz = m (3 r^2 + L^2) / 12 -->
          <inertial pos="0.30 0 0" mass="18.0" diaginertia="0.0576 0.5688 0.5688"/>
          <geom fromto="0 0 0 0.60 0 0" size="0.08"/>
          <body name="forearm" pos="0.60 0 0">
            <joint name="j4" axis="0 1 0"/>
            <inertial pos="0.275 0 0" mass="10.0" diaginertia="0.018 0.2611 0.2611"/>
            <geom fromto="0 0 0 0.55 0 0"/>
            <body name="wrist_roll" pos="0.55 0 0">
              <joint name="w1" axis="1 0 0"/>
              <inertial pos="0 0 0" mass="1.0" diaginertia="0.002 0.002 0.002"/>
              <body name="wrist_pitch" pos="0 0 0">
                <joint name="w2" axis="0 1 0"/>
                <inertial pos="0 0 0" mass="1.0" diaginertia="0.002 0.002 0.002"/>
                <body name="wrist_flange" pos="0 0 0">
                  <joint name="w3" axis="1 0 0"/>
                  <inertial pos="0.10 0 0" mass="4.0" diaginertia="0.008 0.02 0.02"/>
                  <geom fromto="0 0 0 0.20 0 0" size="0.05"/>
                  <site name="ee" pos="0.20 0 0"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <general name="m1" joint="j1" dyntype="filter" dynprm="0.002" gainprm="1" biasprm="0 0 0" forcerange="-500 500"/>
    <general name="m2" joint="j2" dyntype="filter" dynprm="0.002" gainprm="1" biasprm="0 0 0" forcerange="-500 500"/>
    <general name="m3" joint="j3" dyntype="filter" dynprm="0.002" gainprm="1" biasprm="0 0 0" forcerange="-250 250"/>
    <general name="m4" joint="j4" dyntype="filter" dynprm="0.002" gainprm="1" biasprm="0 0 0" forcerange="-250 250"/>
  </actuator>
</mujoco>
