<!-- Unitree Go1, written for dwqpp from public parameters (docs/reference.md, "Unitree Go1").
     Collision primitives only: box trunk, sphere head, capsule thighs and calves, sphere feet (hips: visual only).
     PD control runs inside mj_step as position servos: force = s*Kp*(q* - q) - s*Kd*qd, clamped to the torque limit,
     so the 200 Hz PD loop needs no Python (the env sets ctrl = q* once per 50 Hz policy step). -->
<mujoco model="go1">
  <compiler angle="radian" autolimits="true"/>
  <default>
    <default class="go1">
      <joint damping="0.0" frictionloss="0.0"/>
      <geom contype="0" conaffinity="1" condim="3" friction="1.0 0.005 0.0001" group="1"/>
      <general gaintype="fixed" biastype="affine" gainprm="25" biasprm="0 -25 -0.7" forcelimited="true"/>
      <default class="hip_joint">
        <joint axis="1 0 0" range="-0.863 0.863" armature="0.0040"/>
        <general forcerange="-23.7 23.7"/>
      </default>
      <default class="thigh_joint">
        <joint axis="0 1 0" range="-0.686 4.501" armature="0.0040"/>
        <general forcerange="-23.7 23.7"/>
      </default>
      <default class="calf_joint">
        <joint axis="0 1 0" range="-2.818 -0.888" armature="0.0091"/>
        <general forcerange="-35.55 35.55"/>
      </default>
      <default class="hip_vis"><geom type="capsule" size="0.046 0.02" zaxis="0 1 0" contype="0" conaffinity="0" group="2" mass="0"/></default>
      <default class="thigh_col"><geom type="capsule" size="0.015" fromto="0 0 0 0 0 -0.19" mass="0"/></default>
      <default class="calf_col"><geom type="capsule" size="0.01" fromto="0 0 0 0 0 -0.19" mass="0"/></default>
      <default class="foot_col"><geom type="sphere" size="0.023" pos="0 0 -0.213" mass="0" priority="1"/></default>
    </default>
  </default>

  <worldbody>
    <body name="trunk" childclass="go1">
      <inertial pos="0.0223 0.002 -0.0005" mass="5.204" diaginertia="0.0168 0.0630 0.0717"/>
      <geom name="trunk" type="box" size="0.13 0.09 0.05" mass="0"/>
      <geom name="head" type="sphere" size="0.06" pos="0.24 0 0" mass="0"/>
      <site name="imu" pos="0 0 0"/>
      <!-- D435-like depth camera on the head, optical axis = site x, tilted 45 deg down (rotation about +y). -->
      <site name="depth_camera" pos="0.28 0 0.03" euler="0 0.7853981634 0"/>

      <body name="FL_hip" pos="0.1881 0.04675 0">
        <inertial pos="-0.0049 -0.0058 0.0" mass="0.68" diaginertia="0.00048 0.00088 0.00058"/>
        <joint name="FL_hip_joint" class="hip_joint"/>
        <geom class="hip_vis"/>
        <body name="FL_thigh" pos="0 0.08 0">
          <inertial pos="-0.0030 -0.0195 -0.0262" mass="1.009" diaginertia="0.0055 0.0052 0.0011"/>
          <joint name="FL_thigh_joint" class="thigh_joint"/>
          <geom name="FL_thigh" class="thigh_col"/>
          <body name="FL_calf" pos="0 0 -0.213">
            <inertial pos="0.0059 0.0 -0.1332" mass="0.256" diaginertia="0.0016 0.0016 0.00004"/>
            <joint name="FL_calf_joint" class="calf_joint"/>
            <geom name="FL_calf" class="calf_col"/>
            <geom name="FL_foot" class="foot_col"/>
            <site name="FL_foot" pos="0 0 -0.213"/>
          </body>
        </body>
      </body>

      <body name="FR_hip" pos="0.1881 -0.04675 0">
        <inertial pos="-0.0049 0.0058 0.0" mass="0.68" diaginertia="0.00048 0.00088 0.00058"/>
        <joint name="FR_hip_joint" class="hip_joint"/>
        <geom class="hip_vis"/>
        <body name="FR_thigh" pos="0 -0.08 0">
          <inertial pos="-0.0030 0.0195 -0.0262" mass="1.009" diaginertia="0.0055 0.0052 0.0011"/>
          <joint name="FR_thigh_joint" class="thigh_joint"/>
          <geom name="FR_thigh" class="thigh_col"/>
          <body name="FR_calf" pos="0 0 -0.213">
            <inertial pos="0.0059 0.0 -0.1332" mass="0.256" diaginertia="0.0016 0.0016 0.00004"/>
            <joint name="FR_calf_joint" class="calf_joint"/>
            <geom name="FR_calf" class="calf_col"/>
            <geom name="FR_foot" class="foot_col"/>
            <site name="FR_foot" pos="0 0 -0.213"/>
          </body>
        </body>
      </body>

      <body name="RL_hip" pos="-0.1881 0.04675 0">
        <inertial pos="0.0049 -0.0058 0.0" mass="0.68" diaginertia="0.00048 0.00088 0.00058"/>
        <joint name="RL_hip_joint" class="hip_joint"/>
        <geom class="hip_vis"/>
        <body name="RL_thigh" pos="0 0.08 0">
          <inertial pos="-0.0030 -0.0195 -0.0262" mass="1.009" diaginertia="0.0055 0.0052 0.0011"/>
          <joint name="RL_thigh_joint" class="thigh_joint"/>
          <geom name="RL_thigh" class="thigh_col"/>
          <body name="RL_calf" pos="0 0 -0.213">
            <inertial pos="0.0059 0.0 -0.1332" mass="0.256" diaginertia="0.0016 0.0016 0.00004"/>
            <joint name="RL_calf_joint" class="calf_joint"/>
            <geom name="RL_calf" class="calf_col"/>
            <geom name="RL_foot" class="foot_col"/>
            <site name="RL_foot" pos="0 0 -0.213"/>
          </body>
        </body>
      </body>

      <body name="RR_hip" pos="-0.1881 -0.04675 0">
        <inertial pos="0.0049 0.0058 0.0" mass="0.68" diaginertia="0.00048 0.00088 0.00058"/>
        <joint name="RR_hip_joint" class="hip_joint"/>
        <geom class="hip_vis"/>
        <body name="RR_thigh" pos="0 -0.08 0">
          <inertial pos="-0.0030 0.0195 -0.0262" mass="1.009" diaginertia="0.0055 0.0052 0.0011"/>
          <joint name="RR_thigh_joint" class="thigh_joint"/>
          <geom name="RR_thigh" class="thigh_col"/>
          <body name="RR_calf" pos="0 0 -0.213">
            <inertial pos="0.0059 0.0 -0.1332" mass="0.256" diaginertia="0.0016 0.0016 0.00004"/>
            <joint name="RR_calf_joint" class="calf_joint"/>
            <geom name="RR_calf" class="calf_col"/>
            <geom name="RR_foot" class="foot_col"/>
            <site name="RR_foot" pos="0 0 -0.213"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="FL_hip" joint="FL_hip_joint" class="hip_joint"/>
    <general name="FL_thigh" joint="FL_thigh_joint" class="thigh_joint"/>
    <general name="FL_calf" joint="FL_calf_joint" class="calf_joint"/>
    <general name="FR_hip" joint="FR_hip_joint" class="hip_joint"/>
    <general name="FR_thigh" joint="FR_thigh_joint" class="thigh_joint"/>
    <general name="FR_calf" joint="FR_calf_joint" class="calf_joint"/>
    <general name="RL_hip" joint="RL_hip_joint" class="hip_joint"/>
    <general name="RL_thigh" joint="RL_thigh_joint" class="thigh_joint"/>
    <general name="RL_calf" joint="RL_calf_joint" class="calf_joint"/>
    <general name="RR_hip" joint="RR_hip_joint" class="hip_joint"/>
    <general name="RR_thigh" joint="RR_thigh_joint" class="thigh_joint"/>
    <general name="RR_calf" joint="RR_calf_joint" class="calf_joint"/>
  </actuator>
</mujoco>
