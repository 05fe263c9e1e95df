<!--
  Flexiv Rizon 4-like 7-DoF arm with a Robotiq 2F-85-like parallel gripper and an
  L515-like wrist camera. Kinematics after Flexiv's published Rizon 4 description (flexiv_description).

  One source for both simulators: MuJoCo includes this file into the fish-tank scene,
  Pinocchio loads it with buildModelFromMJCF. The arm base stays at the origin here
  (pin 4.1 drops the root body's pos/quat); the scene places the base with world_T_base.

  Frames
    tcp        fingertip centre; z = approach, y = closing, x = y cross z.
    wrist_cam  optical frame in the OpenCV convention (x right, y down, z forward).
  The graspnetAPI grasp frame (x approach, y closing, z height) relates to the TCP by the
  fixed transform in robots/gripper.py (tcp_R_grasp) - the one place it is stated.

  Collision bits: world and fish are contype 1 / conaffinity 1; the robot is contype 2 /
  conaffinity 1, so robot links touch the world and the fish but never each other.
-->
<mujoco model="rizon4_2f85">
  <compiler angle="radian" autolimits="true"/>

  <custom>
    <!-- rad/s, joint order 1..7 (MJCF has no velocity-limit attribute). -->
    <numeric name="joint_velocity_limits" data="2.0944 2.0944 2.4435 2.4435 4.8869 4.8869 4.8869"/>
  </custom>

  <default>
    <default class="robot">
      <!-- The fluid density is global: zero coefficients keep water drag off the robot in air. -->
      <geom contype="2" conaffinity="1" fluidshape="ellipsoid" fluidcoef="0 0 0 0 0"
            rgba="0.85 0.86 0.88 1" group="1"/>
      <joint armature="0.1" damping="0.5" actuatorgravcomp="true"/>
      <default class="pad">
        <!-- condim 4 (torsional friction) and mu 0.2 hold a wet fish (tested in tests/sim_fish). -->
        <geom type="box" condim="4" friction="0.2 0.02 0.001" solref="0.004 1"
              solimp="0.95 0.99 0.001" rgba="0.15 0.15 0.15 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" childclass="robot">
      <inertial pos="0 0 0.07" mass="3.0" diaginertia="0.02 0.02 0.015"/>
      <geom name="base_geom" type="cylinder" size="0.075 0.0775" pos="0 0 0.0775"/>

      <body name="link1" pos="0 0 0.155" euler="0 0 -3.14159265359" gravcomp="1">
        <inertial pos="0 0.015 0.1" mass="3.7" diaginertia="0.03 0.03 0.008"/>
        <joint name="joint1" axis="0 0 1" range="-2.7925 2.7925"/>
        <geom type="capsule" size="0.06" fromto="0 0 0 0 0.03 0.21"/>

        <body name="link2" pos="0 0.03 0.21" gravcomp="1">
          <inertial pos="0 0.02 0.1" mass="2.7" diaginertia="0.025 0.025 0.006"/>
          <joint name="joint2" axis="0 1 0" range="-2.2689 2.2689"/>
          <geom type="capsule" size="0.055" fromto="0 0 0 0 0.035 0.205"/>

          <body name="link3" pos="0 0.035 0.205" gravcomp="1">
            <inertial pos="-0.01 -0.01 0.1" mass="2.7" diaginertia="0.02 0.02 0.005"/>
            <joint name="joint3" axis="0 0 1" range="-2.9671 2.9671"/>
            <geom type="capsule" size="0.05" fromto="0 0 0 -0.02 -0.03 0.19"/>

            <body name="link4" pos="-0.02 -0.03 0.19" euler="0 0 -3.14159265359" gravcomp="1">
              <inertial pos="-0.01 0.01 0.1" mass="2.4" diaginertia="0.018 0.018 0.004"/>
              <joint name="joint4" axis="0 1 0" range="-1.8675 2.6878"/>
              <geom type="capsule" size="0.045" fromto="0 0 0 -0.02 0.025 0.195"/>

              <body name="link5" pos="-0.02 0.025 0.195" euler="0 0 -3.14159265359" gravcomp="1">
                <inertial pos="0 0.015 0.09" mass="2.1" diaginertia="0.012 0.012 0.003"/>
                <joint name="joint5" axis="0 0 1" range="-2.9671 2.9671"/>
                <geom type="capsule" size="0.04" fromto="0 0 0 0 0.03 0.19"/>

                <body name="link6" pos="0 0.03 0.19" gravcomp="1">
                  <inertial pos="-0.03 0.035 0.06" mass="2.4" diaginertia="0.008 0.008 0.004"/>
                  <joint name="joint6" axis="0 1 0" range="-1.3963 4.5379"/>
                  <geom type="capsule" size="0.04" fromto="0 0 0 -0.055 0.07 0.11"/>

                  <body name="link7" pos="-0.055 0.07 0.11" euler="0 -1.57079632679 0" gravcomp="1">
                    <inertial pos="0 0 0.04" mass="1.0" diaginertia="0.002 0.002 0.001"/>
                    <joint name="joint7" axis="0 0 1" range="-2.9671 2.9671"/>
                    <geom type="cylinder" size="0.04 0.0405" pos="0 0 0.0405"/>
                    <site name="flange" pos="0 0 0.081" size="0.005"/>

                    <body name="gripper" pos="0 0 0.081" gravcomp="1">
                      <inertial pos="0 0 0.045" mass="0.9" diaginertia="0.0012 0.0012 0.0008"/>
                      <geom name="gripper_housing" type="box" size="0.035 0.045 0.045" pos="0 0 0.045"
                            rgba="0.2 0.2 0.22 1"/>
                      <!-- Fingertips at z = 0.14; the TCP is their centre. -->
                      <site name="tcp" pos="0 0 0.14" size="0.004" rgba="1 0 0 1"/>
                      <!-- L515-like camera 8.5 cm off-axis beside the housing, 7.5 cm behind the
                           fingertips, tilted 33 deg toward the approach axis; the housing's edge
                           stays just outside its view. At the pre-grasp pose the target's top is
                           ~1 cm beyond the TCP (3.5 cm back, minus the grasp depth): 12 deg off the
                           image centre at ~0.12 m, beyond the 0.1 m minimum range. -->
                      <geom name="camera_housing" type="box" size="0.012 0.031 0.013" pos="-0.091 0 0.059"
                            rgba="0.1 0.1 0.1 1"/>
                      <camera name="wrist_cam" pos="-0.085 0 0.065" fovy="55"
                              xyaxes="0 1 0 0.83761 0 -0.54627"/>
                      <site name="wrist_cam" pos="-0.085 0 0.065" size="0.004"
                            xyaxes="0 1 0 -0.83761 0 0.54627"/>
                      <body name="finger_left" pos="0 0 0.0925" gravcomp="1">
                        <inertial pos="0 0.004 0.025" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
                        <!-- q = distance of the pad's inner face from the centre: width = 2 q. -->
                        <joint name="finger_left" type="slide" axis="0 1 0" range="0 0.0425"
                               armature="0.01" damping="2" actuatorgravcomp="false"/>
                        <geom name="pad_left" class="pad" size="0.011 0.004 0.02375" pos="0 0.004 0.02375"/>
                      </body>
                      <body name="finger_right" pos="0 0 0.0925" gravcomp="1">
                        <inertial pos="0 -0.004 0.025" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
                        <joint name="finger_right" type="slide" axis="0 -1 0" range="0 0.0425"
                               armature="0.01" damping="2" actuatorgravcomp="false"/>
                        <geom name="pad_right" class="pad" size="0.011 0.004 0.02375" pos="0 -0.004 0.02375"/>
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
    <!-- Joint torques tau = ctrl + biasprm . (1, q, qd), limited to forcerange. Alone (bias 0)
         these are plain torque motors; the simulated arm driver sets the bias to (0, -kp, -kd)
         so that MuJoCo closes its joint PD loop on every physics step. -->
    <general name="joint1" joint="joint1" biastype="affine" forcerange="-123 123"/>
    <general name="joint2" joint="joint2" biastype="affine" forcerange="-123 123"/>
    <general name="joint3" joint="joint3" biastype="affine" forcerange="-64 64"/>
    <general name="joint4" joint="joint4" biastype="affine" forcerange="-64 64"/>
    <general name="joint5" joint="joint5" biastype="affine" forcerange="-39 39"/>
    <general name="joint6" joint="joint6" biastype="affine" forcerange="-39 39"/>
    <general name="joint7" joint="joint7" biastype="affine" forcerange="-39 39"/>
    <!-- Finger positions (m) with the grip force capped; the driver ramps the setpoint
         over the configured closing time. forcerange is rewritten from the gripper config. -->
    <position name="finger_left" joint="finger_left" kp="3000" kv="30" ctrlrange="0 0.0425"
              forcerange="-20 20"/>
    <position name="finger_right" joint="finger_right" kp="3000" kv="30" ctrlrange="0 0.0425"
              forcerange="-20 20"/>
  </actuator>
</mujoco>
