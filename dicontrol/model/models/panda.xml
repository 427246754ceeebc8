<!-- panda: the Franka Emika Panda, 7 revolute joints, with the hand as a rigid
     payload and the end-effector site at the hand's tool centre point.

     Kinematics: Franka's published modified-DH table (a, d, alpha per joint:
     0/0.333/0, 0/0/-pi/2, 0/0.316/pi/2, 0.0825/0/pi/2, -0.0825/0.384/-pi/2,
     0/0/pi/2, 0.088/0/pi/2, flange d = 0.107), written as each body's pos and
     quat (a rotation of alpha about x); the hand is turned -pi/4 about the
     flange z axis and its tool centre point is 0.1034 m out along z.
     Link masses, centres of mass and inertias (about the centre of mass, axes
     of link frame i): Gaz, Cognetti, Oliva, Robuffo Giordano, De Luca, "Dynamic
     Identification of the Franka Emika Panda Robot With Retrieval of Feasible
     Parameters Using Penalty-Based Optimization", IEEE RA-L 4(4), 2019, Tables
     VIII-IX (as carried by franka_ros' inertial.yaml); the hand's (0.73 kg) is
     franka_ros', not identified by Gaz et al.
     Torque limits 87 N m (joints 1-4) and 12 N m (5-7) as published by Franka.
     Not published, chosen here: armature 0.1 kg m^2 (1-4) and 0.05 (5-7),
     viscous 0.5 / 0.2 N m s/rad and Coulomb 0.3 / 0.15 N m friction, actuator
     lag 2 ms as on the other robots.  Joint position limits as published by
     Franka, modelled (range): +-2.8973 (1, 3, 5, 7), +-1.7628 (2),
     [-3.0718, -0.0698] (4), [-0.0175, 3.7525] (6) rad.
     Single source of truth for MuJoCo and Pinocchio.  Units: SI. -->
<mujoco model="panda">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0005" gravity="0 0 -9.81" integrator="implicitfast"/>
  <default>
    <joint type="hinge" axis="0 0 1" armature="0.1" damping="0.5" frictionloss="0.3"/>
    <default class="wrist">
      <joint armature="0.05" damping="0.2" frictionloss="0.15"/>
    </default>
    <geom type="capsule" size="0.05" contype="0" conaffinity="0"/>
  </default>
  <worldbody>
    <body name="link1" pos="0 0 0.333">
      <joint name="j1" range="-2.8973 2.8973"/>
      <inertial pos="0.003875 0.002081 -0.04762" mass="4.970684"
                fullinertia="0.70337 0.70661 0.009117 -0.000139 0.006772 0.019169"/>
      <geom fromto="0 0 -0.333 0 0 0"/>
      <body name="link2" quat="1 -1 0 0">
        <joint name="j2" range="-1.7628 1.7628"/>
        <inertial pos="-0.003141 -0.02872 0.003495" mass="0.646926"
                  fullinertia="0.007962 0.02811 0.025995 -0.003925 0.010254 0.000704"/>
        <geom fromto="0 0 0 0 -0.316 0"/>
        <body name="link3" pos="0 -0.316 0" quat="1 1 0 0">
          <joint name="j3" range="-2.8973 2.8973"/>
          <inertial pos="0.027518 0.039252 -0.066502" mass="3.228604"
                    fullinertia="0.037242 0.036155 0.01083 -0.004761 -0.011396 -0.012805"/>
          <geom fromto="0 0 0 0.0825 0 0"/>
          <body name="link4" pos="0.0825 0 0" quat="1 1 0 0">
            <joint name="j4" range="-3.0718 -0.0698"/>
            <inertial pos="-0.05317 0.104419 0.027454" mass="3.587895"
                      fullinertia="0.025853 0.019552 0.028323 0.007796 -0.001332 0.008641"/>
            <geom fromto="0 0 0 -0.0825 0.384 0"/>
            <body name="link5" pos="-0.0825 0.384 0" quat="1 -1 0 0">
              <joint name="j5" class="wrist" range="-2.8973 2.8973"/>
              <inertial pos="-0.011953 0.041065 -0.038437" mass="1.225946"
                        fullinertia="0.035549 0.029474 0.008627 -0.002117 -0.004037 0.000229"/>
              <body name="link6" quat="1 1 0 0">
                <joint name="j6" class="wrist" range="-0.0175 3.7525"/>
                <inertial pos="0.060149 -0.014117 -0.010517" mass="1.666555"
                          fullinertia="0.001964 0.004354 0.005433 0.000109 -0.001158 0.000341"/>
                <geom fromto="0 0 0 0.088 0 0"/>
                <body name="link7" pos="0.088 0 0" quat="1 1 0 0">
                  <joint name="j7" class="wrist" range="-2.8973 2.8973"/>
                  <inertial pos="0.010517 -0.004252 0.061597" mass="0.735522"
                            fullinertia="0.012516 0.010027 0.004815 -0.000428 -0.001196 -0.000741"/>
                  <geom fromto="0 0 0 0 0 0.107"/>
                  <body name="hand" pos="0 0 0.107" quat="0.9238795 0 0 -0.3826834">
                    <inertial pos="-0.01 0 0.03" mass="0.73" diaginertia="0.001 0.0025 0.0017"/>
                    <geom fromto="0 0 0 0 0 0.1034" size="0.03"/>
                    <site name="ee" pos="0 0 0.1034"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <general name="m1" joint="j1" dyntype="filter" dynprm="0.002" gainprm="1" biasprm="0 0 0" forcerange="-87 87"/>
    <general name="m2" joint="j2" dyntype="filter" dynprm="0.002" gainprm="1" biasprm="0 0 0" forcerange="-87 87"/>
    <general name="m3" joint="j3" dyntype="filter" dynprm="0.002" gainprm="1" biasprm="0 0 0" forcerange="-87 87"/>
    <general name="m4" joint="j4" dyntype="filter" dynprm="0.002" gainprm="1" biasprm="0 0 0" forcerange="-87 87"/>
    <general name="m5" joint="j5" dyntype="filter" dynprm="0.002" gainprm="1" biasprm="0 0 0" forcerange="-12 12"/>
    <general name="m6" joint="j6" dyntype="filter" dynprm="0.002" gainprm="1" biasprm="0 0 0" forcerange="-12 12"/>
    <general name="m7" joint="j7" dyntype="filter" dynprm="0.002" gainprm="1" biasprm="0 0 0" forcerange="-12 12"/>
  </actuator>
</mujoco>
