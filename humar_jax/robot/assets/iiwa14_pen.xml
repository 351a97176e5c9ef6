<!--
  KUKA LBR iiwa 14 holding a pen over a whiteboard: humar-jax's own primitive-geometry model.

  The kinematics and inertias (body pos/quat, inertial mass/pos/quat/diaginertia, joint axes and
  ranges, torque limits as actuator ctrlrange) are copied verbatim from MuJoCo Menagerie's
  kuka_iiwa_14/iiwa14.xml (BSD-3-Clause, Copyright 2012-2022 Robot Locomotion Group @ CSAIL; that
  description is derived from Drake's iiwa14 URDF). The meshes are replaced by capsules and
  cylinders (visual only: contype=conaffinity=0), so this file loads without any data file.
  tests/test_robot_scene.py checks that the forward kinematics equal Menagerie's to 1e-6.

  Added here (not in Menagerie): joint damping and armature (see humar_jax/robot/scene.py), a pen
  body on the flange, a board, a floor and a light. humar_jax.robot.scene.load_model() rewrites the
  board pose/size and the pen length from a SceneConfig; the numbers below are its defaults.
  Only the pen-tip sphere and the board collide (contype/conaffinity 2).
-->
<mujoco model="iiwa14_pen">
  <compiler angle="radian" autolimits="true"/>

  <!-- elliptic friction cones: with pyramidal ones the sliding pen tip bounced off the board (see scene.py) -->
  <option integrator="implicitfast" timestep="0.002" cone="elliptic"/>

  <default>
    <default class="iiwa">
      <geom contype="0" conaffinity="0" group="2" material="gray"/>
      <joint axis="0 0 1" damping="2" armature="0.01"/>
      <default class="joint1">
        <joint range="-2.96706 2.96706"/>
        <default class="joint2">
          <joint range="-2.0944 2.0944"/>
        </default>
      </default>
      <default class="joint3">
        <joint range="-3.05433 3.05433"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="gray" rgba="0.4 0.4 0.4 1"/>
    <material name="orange" rgba="1 0.423529 0.0392157 1"/>
    <material name="pen" rgba="0.1 0.2 0.8 1"/>
    <material name="board" rgba="0.95 0.95 0.95 1"/>
    <texture name="grid" type="2d" builtin="checker" rgb1=".2 .3 .4" rgb2=".1 .15 .2" width="512" height="512"/>
    <material name="grid" texture="grid" texrepeat="4 4" texuniform="true"/>
  </asset>

  <worldbody>
    <light name="top" pos="0.3 0 2" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="2 2 0.01" material="grid" contype="0" conaffinity="0"/>

    <body name="board" pos="0.55 0 0.2">
      <!-- body origin = centre of the writing surface; body z = outward surface normal -->
      <geom name="board" type="box" size="0.3 0.25 0.01" pos="0 0 -0.01" material="board"
            contype="2" conaffinity="2" condim="3" friction="0.3 0.005 0.0001"/>
      <site name="board_frame" size="0.005" rgba="0 1 0 1" group="4"/>
    </body>

    <body name="base" childclass="iiwa">
      <inertial mass="5" pos="-0.1 0 0.07" diaginertia="0.05 0.06 0.03"/>
      <geom type="cylinder" size="0.12 0.0775" pos="0 0 0.0775"/>
      <body name="link1" pos="0 0 0.1575">
        <inertial mass="5.76" pos="0 -0.03 0.12" diaginertia="0.0333 0.033 0.0123"/>
        <joint name="joint1" class="joint1"/>
        <geom type="capsule" size="0.075" fromto="0 0 0.02 0 -0.03 0.16"/>
        <body name="link2" pos="0 0 0.2025" quat="0 0 1 1">
          <inertial mass="6.35" pos="0.0003 0.059 0.042" diaginertia="0.0305 0.0304 0.011" quat="0 0 1 1"/>
          <joint name="joint2" class="joint2"/>
          <geom type="cylinder" size="0.09 0.07" material="orange"/>
          <geom type="capsule" size="0.07" fromto="0 0.03 0.04 0 0.17 0.01" material="orange"/>
          <body name="link3" pos="0 0.2045 0" quat="0 0 1 1">
            <inertial mass="3.5" pos="0 0.03 0.13" diaginertia="0.025 0.0238 0.0076"/>
            <joint name="joint3" class="joint1"/>
            <geom type="capsule" size="0.065" fromto="0 0 0.03 0 0.04 0.18"/>
            <body name="link4" pos="0 0 0.2155" quat="1 1 0 0">
              <inertial mass="3.5" pos="0 0.067 0.034" diaginertia="0.017 0.0164 0.006" quat="1 1 0 0"/>
              <joint name="joint4" class="joint2"/>
              <geom type="cylinder" size="0.078 0.065" material="orange"/>
              <geom type="capsule" size="0.063" fromto="0 0.03 0.045 0 0.16 0.02" material="orange"/>
              <body name="link5" pos="0 0.1845 0" quat="0 0 1 1">
                <inertial mass="3.5" pos="0.0001 0.021 0.076" diaginertia="0.01 0.0087 0.00449"/>
                <joint name="joint5" class="joint1"/>
                <geom type="capsule" size="0.055" fromto="0 0 0.03 0 0.06 0.17"/>
                <body name="link6" pos="0 0 0.2155" quat="1 1 0 0">
                  <inertial mass="1.8" pos="0 0.0006 0.0004" diaginertia="0.0049 0.0047 0.0036" quat="1 1 0 0"/>
                  <joint name="joint6" class="joint2"/>
                  <geom type="cylinder" size="0.07 0.06" material="orange"/>
                  <body name="link7" pos="0 0.081 0" quat="0 0 1 1">
                    <inertial mass="1.2" pos="0 0 0.02" diaginertia="0.001 0.001 0.001"/>
                    <joint name="joint7" class="joint3"/>
                    <geom type="cylinder" size="0.05 0.0225" pos="0 0 0.0225"/>
                    <body name="attachment" pos="0 0 0.045" quat="0 0 0 1">
                      <site name="attachment_site" rgba="1 0 0 1" size="0.01" group="1"/>
                      <!-- the pen holder (rigid on the flange) and the pen on a spring-loaded slide along
                           the flange's +z axis; pen_mount is where the tip is with the pen fully out -->
                      <geom name="pen_holder" type="cylinder" size="0.014 0.02" pos="0 0 0.02" material="gray"/>
                      <site name="pen_mount" pos="0 0 0.12" size="0.002" rgba="0 1 0 1" group="4"/>
                      <body name="pen">
                        <!-- q = how far the pen is pushed into the holder (m); the spring pushes it out
                             with stiffness * (q - springref) = 400 N/m * (q + 0.0025 m): 1 N preload -->
                        <joint name="pen_slide" type="slide" axis="0 0 -1" range="0 0.012" stiffness="400"
                               springref="-0.0025" damping="4" armature="0"/>
                        <inertial mass="0.02" pos="0 0 0.06" diaginertia="2.5e-5 2.5e-5 6e-7"/>
                        <geom name="pen_barrel" type="capsule" size="0.008" fromto="0 0 0.008 0 0 0.104"
                              material="pen"/>
                        <geom name="pen_tip" type="sphere" size="0.004" pos="0 0 0.116" rgba="0 0 0 1"
                              contype="2" conaffinity="2" condim="3" friction="0.3 0.005 0.0001"/>
                        <site name="pen_tip" pos="0 0 0.12" size="0.003" rgba="1 0 0 1" group="1"/>
                      </body>
                    </body>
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
    <!-- joint torque motors, limits as Menagerie's (the iiwa 14 spec sheet's torque limits) -->
    <motor name="joint1" joint="joint1" ctrlrange="-320 320"/>
    <motor name="joint2" joint="joint2" ctrlrange="-320 320"/>
    <motor name="joint3" joint="joint3" ctrlrange="-176 176"/>
    <motor name="joint4" joint="joint4" ctrlrange="-176 176"/>
    <motor name="joint5" joint="joint5" ctrlrange="-110 110"/>
    <motor name="joint6" joint="joint6" ctrlrange="-40 40"/>
    <motor name="joint7" joint="joint7" ctrlrange="-40 40"/>
  </actuator>
</mujoco>
