<mujoco model="elspider">
  <!-- ElSpider heavy-duty hexapod (Wang et al., IEEE Access 2019, Table 2). Sources: README.md. -->
  <compiler angle="radian" autolimits="true"/>
  <!-- Elliptic cones with a high impratio: MuJoCo's soft contacts otherwise let a 330 kg robot
       creep down a 20° slope (measured: 5 cm per step at the default impratio 1). -->
  <option timestep="0.001" integrator="Euler" cone="elliptic" impratio="100">
    <flag warmstart="enable"/>
  </option>

  <default>
    <default class="elspider">
      <joint type="hinge" axis="0 1 0" damping="0" armature="0" frictionloss="0"/>
      <geom contype="0" conaffinity="0" group="2" density="0" rgba="0.55 0.57 0.6 1"/>
      <motor ctrllimited="true"/>
      <default class="coxa">
        <joint axis="0 0 1" range="-0.785398 0.785398"/>
        <motor ctrlrange="-400 400"/>
      </default>
      <default class="thigh">
        <joint range="-1.308997 1.308997"/>
        <motor ctrlrange="-1200 1200"/>
      </default>
      <default class="shank">
        <joint range="-1.570796 1.570796"/>
        <motor ctrlrange="-800 800"/>
      </default>
      <default class="collision">
        <geom contype="1" conaffinity="0" group="3" condim="3" priority="0"
              friction="0.1 0.005 0.0001" solref="0.01 1" solimp="0.95 0.99 0.001"/>
      </default>
      <site group="4" size="0.01" rgba="1 0.2 0.2 1"/>
    </default>
  </default>

  <worldbody>
    <body name="trunk" pos="0 0 0.525" childclass="elspider">
      <freejoint name="root"/>
      <!-- solid cylinder r = 0.4 m, h = 0.2 m, 121.9 kg: Ixx = Iyy = m(3r^2+h^2)/12, Izz = m r^2/2 -->
      <inertial pos="0 0 0" mass="121.9" diaginertia="5.28233 5.28233 9.752"/>
      <geom name="trunk_visual" type="cylinder" size="0.4 0.1" rgba="0.2 0.3 0.5 1"/>
      <geom name="trunk_collision" class="collision" type="cylinder" size="0.4 0.1"/>
      <site name="imu" pos="0 0 0"/>
      <camera name="track" mode="trackcom" pos="0 -4.5 2.2" xyaxes="1 0 0 0 0.44 0.9"/>
      <body name="LF_coxa" pos="0.346410162 0.200000000 0" euler="0 0 0.523598776">
        <!-- coxa: rod 0.18 m, 3.6 kg (Table 2), r = 0.06 m -->
        <inertial pos="0.09 0 0" mass="3.6" diaginertia="0.00648 0.01296 0.01296"/>
        <joint name="LF_coxa" class="coxa"/>
        <geom type="capsule" fromto="0 0 0 0.18 0 0" size="0.06"/>
        <body name="LF_thigh" pos="0.18 0 0">
          <!-- thigh: rod 0.5 m, 22 kg (Table 2), r = 0.06 m -->
          <inertial pos="0.25 0 0" mass="22" diaginertia="0.0396 0.4781 0.4781"/>
          <joint name="LF_thigh" class="thigh"/>
          <geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.05"/>
          <body name="LF_shank" pos="0.5 0 0">
            <!-- shank: rod 0.5 m, 7.2 kg (Table 2), r = 0.04 m -->
            <inertial pos="0 0 -0.25" mass="7.2" diaginertia="0.15288 0.15288 0.00576"/>
            <joint name="LF_shank" class="shank"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.5" size="0.035"/>
            <body name="LF_foot" pos="0 0 -0.5">
              <!-- foot: sphere r = 0.025 m, 0.2 kg (Table 2): I = 2/5 m r^2 -->
              <inertial pos="0 0 0" mass="0.2" diaginertia="5e-05 5e-05 5e-05"/>
              <geom name="LF_foot" class="collision" type="sphere" size="0.025"/>
              <geom type="sphere" size="0.025" rgba="0.1 0.1 0.1 1"/>
              <site name="LF_foot" pos="0 0 0"/>
            </body>
          </body>
        </body>
      </body>
      <body name="LM_coxa" pos="0.000000000 0.400000000 0" euler="0 0 1.570796327">
        <!-- coxa: rod 0.18 m, 3.6 kg (Table 2), r = 0.06 m -->
        <inertial pos="0.09 0 0" mass="3.6" diaginertia="0.00648 0.01296 0.01296"/>
        <joint name="LM_coxa" class="coxa"/>
        <geom type="capsule" fromto="0 0 0 0.18 0 0" size="0.06"/>
        <body name="LM_thigh" pos="0.18 0 0">
          <!-- thigh: rod 0.5 m, 22 kg (Table 2), r = 0.06 m -->
          <inertial pos="0.25 0 0" mass="22" diaginertia="0.0396 0.4781 0.4781"/>
          <joint name="LM_thigh" class="thigh"/>
          <geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.05"/>
          <body name="LM_shank" pos="0.5 0 0">
            <!-- shank: rod 0.5 m, 7.2 kg (Table 2), r = 0.04 m -->
            <inertial pos="0 0 -0.25" mass="7.2" diaginertia="0.15288 0.15288 0.00576"/>
            <joint name="LM_shank" class="shank"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.5" size="0.035"/>
            <body name="LM_foot" pos="0 0 -0.5">
              <!-- foot: sphere r = 0.025 m, 0.2 kg (Table 2): I = 2/5 m r^2 -->
              <inertial pos="0 0 0" mass="0.2" diaginertia="5e-05 5e-05 5e-05"/>
              <geom name="LM_foot" class="collision" type="sphere" size="0.025"/>
              <geom type="sphere" size="0.025" rgba="0.1 0.1 0.1 1"/>
              <site name="LM_foot" pos="0 0 0"/>
            </body>
          </body>
        </body>
      </body>
      <body name="LH_coxa" pos="-0.346410162 0.200000000 0" euler="0 0 2.617993878">
        <!-- coxa: rod 0.18 m, 3.6 kg (Table 2), r = 0.06 m -->
        <inertial pos="0.09 0 0" mass="3.6" diaginertia="0.00648 0.01296 0.01296"/>
        <joint name="LH_coxa" class="coxa"/>
        <geom type="capsule" fromto="0 0 0 0.18 0 0" size="0.06"/>
        <body name="LH_thigh" pos="0.18 0 0">
          <!-- thigh: rod 0.5 m, 22 kg (Table 2), r = 0.06 m -->
          <inertial pos="0.25 0 0" mass="22" diaginertia="0.0396 0.4781 0.4781"/>
          <joint name="LH_thigh" class="thigh"/>
          <geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.05"/>
          <body name="LH_shank" pos="0.5 0 0">
            <!-- shank: rod 0.5 m, 7.2 kg (Table 2), r = 0.04 m -->
            <inertial pos="0 0 -0.25" mass="7.2" diaginertia="0.15288 0.15288 0.00576"/>
            <joint name="LH_shank" class="shank"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.5" size="0.035"/>
            <body name="LH_foot" pos="0 0 -0.5">
              <!-- foot: sphere r = 0.025 m, 0.2 kg (Table 2): I = 2/5 m r^2 -->
              <inertial pos="0 0 0" mass="0.2" diaginertia="5e-05 5e-05 5e-05"/>
              <geom name="LH_foot" class="collision" type="sphere" size="0.025"/>
              <geom type="sphere" size="0.025" rgba="0.1 0.1 0.1 1"/>
              <site name="LH_foot" pos="0 0 0"/>
            </body>
          </body>
        </body>
      </body>
      <body name="RF_coxa" pos="0.346410162 -0.200000000 0" euler="0 0 -0.523598776">
        <!-- coxa: rod 0.18 m, 3.6 kg (Table 2), r = 0.06 m -->
        <inertial pos="0.09 0 0" mass="3.6" diaginertia="0.00648 0.01296 0.01296"/>
        <joint name="RF_coxa" class="coxa"/>
        <geom type="capsule" fromto="0 0 0 0.18 0 0" size="0.06"/>
        <body name="RF_thigh" pos="0.18 0 0">
          <!-- thigh: rod 0.5 m, 22 kg (Table 2), r = 0.06 m -->
          <inertial pos="0.25 0 0" mass="22" diaginertia="0.0396 0.4781 0.4781"/>
          <joint name="RF_thigh" class="thigh"/>
          <geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.05"/>
          <body name="RF_shank" pos="0.5 0 0">
            <!-- shank: rod 0.5 m, 7.2 kg (Table 2), r = 0.04 m -->
            <inertial pos="0 0 -0.25" mass="7.2" diaginertia="0.15288 0.15288 0.00576"/>
            <joint name="RF_shank" class="shank"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.5" size="0.035"/>
            <body name="RF_foot" pos="0 0 -0.5">
              <!-- foot: sphere r = 0.025 m, 0.2 kg (Table 2): I = 2/5 m r^2 -->
              <inertial pos="0 0 0" mass="0.2" diaginertia="5e-05 5e-05 5e-05"/>
              <geom name="RF_foot" class="collision" type="sphere" size="0.025"/>
              <geom type="sphere" size="0.025" rgba="0.1 0.1 0.1 1"/>
              <site name="RF_foot" pos="0 0 0"/>
            </body>
          </body>
        </body>
      </body>
      <body name="RM_coxa" pos="0.000000000 -0.400000000 0" euler="0 0 -1.570796327">
        <!-- coxa: rod 0.18 m, 3.6 kg (Table 2), r = 0.06 m -->
        <inertial pos="0.09 0 0" mass="3.6" diaginertia="0.00648 0.01296 0.01296"/>
        <joint name="RM_coxa" class="coxa"/>
        <geom type="capsule" fromto="0 0 0 0.18 0 0" size="0.06"/>
        <body name="RM_thigh" pos="0.18 0 0">
          <!-- thigh: rod 0.5 m, 22 kg (Table 2), r = 0.06 m -->
          <inertial pos="0.25 0 0" mass="22" diaginertia="0.0396 0.4781 0.4781"/>
          <joint name="RM_thigh" class="thigh"/>
          <geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.05"/>
          <body name="RM_shank" pos="0.5 0 0">
            <!-- shank: rod 0.5 m, 7.2 kg (Table 2), r = 0.04 m -->
            <inertial pos="0 0 -0.25" mass="7.2" diaginertia="0.15288 0.15288 0.00576"/>
            <joint name="RM_shank" class="shank"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.5" size="0.035"/>
            <body name="RM_foot" pos="0 0 -0.5">
              <!-- foot: sphere r = 0.025 m, 0.2 kg (Table 2): I = 2/5 m r^2 -->
              <inertial pos="0 0 0" mass="0.2" diaginertia="5e-05 5e-05 5e-05"/>
              <geom name="RM_foot" class="collision" type="sphere" size="0.025"/>
              <geom type="sphere" size="0.025" rgba="0.1 0.1 0.1 1"/>
              <site name="RM_foot" pos="0 0 0"/>
            </body>
          </body>
        </body>
      </body>
      <body name="RH_coxa" pos="-0.346410162 -0.200000000 0" euler="0 0 -2.617993878">
        <!-- coxa: rod 0.18 m, 3.6 kg (Table 2), r = 0.06 m -->
        <inertial pos="0.09 0 0" mass="3.6" diaginertia="0.00648 0.01296 0.01296"/>
        <joint name="RH_coxa" class="coxa"/>
        <geom type="capsule" fromto="0 0 0 0.18 0 0" size="0.06"/>
        <body name="RH_thigh" pos="0.18 0 0">
          <!-- thigh: rod 0.5 m, 22 kg (Table 2), r = 0.06 m -->
          <inertial pos="0.25 0 0" mass="22" diaginertia="0.0396 0.4781 0.4781"/>
          <joint name="RH_thigh" class="thigh"/>
          <geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.05"/>
          <body name="RH_shank" pos="0.5 0 0">
            <!-- shank: rod 0.5 m, 7.2 kg (Table 2), r = 0.04 m -->
            <inertial pos="0 0 -0.25" mass="7.2" diaginertia="0.15288 0.15288 0.00576"/>
            <joint name="RH_shank" class="shank"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.5" size="0.035"/>
            <body name="RH_foot" pos="0 0 -0.5">
              <!-- foot: sphere r = 0.025 m, 0.2 kg (Table 2): I = 2/5 m r^2 -->
              <inertial pos="0 0 0" mass="0.2" diaginertia="5e-05 5e-05 5e-05"/>
              <geom name="RH_foot" class="collision" type="sphere" size="0.025"/>
              <geom type="sphere" size="0.025" rgba="0.1 0.1 0.1 1"/>
              <site name="RH_foot" pos="0 0 0"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="LF_coxa" joint="LF_coxa" class="coxa"/>
    <motor name="LF_thigh" joint="LF_thigh" class="thigh"/>
    <motor name="LF_shank" joint="LF_shank" class="shank"/>
    <motor name="LM_coxa" joint="LM_coxa" class="coxa"/>
    <motor name="LM_thigh" joint="LM_thigh" class="thigh"/>
    <motor name="LM_shank" joint="LM_shank" class="shank"/>
    <motor name="LH_coxa" joint="LH_coxa" class="coxa"/>
    <motor name="LH_thigh" joint="LH_thigh" class="thigh"/>
    <motor name="LH_shank" joint="LH_shank" class="shank"/>
    <motor name="RF_coxa" joint="RF_coxa" class="coxa"/>
    <motor name="RF_thigh" joint="RF_thigh" class="thigh"/>
    <motor name="RF_shank" joint="RF_shank" class="shank"/>
    <motor name="RM_coxa" joint="RM_coxa" class="coxa"/>
    <motor name="RM_thigh" joint="RM_thigh" class="thigh"/>
    <motor name="RM_shank" joint="RM_shank" class="shank"/>
    <motor name="RH_coxa" joint="RH_coxa" class="coxa"/>
    <motor name="RH_thigh" joint="RH_thigh" class="thigh"/>
    <motor name="RH_shank" joint="RH_shank" class="shank"/>
  </actuator>

  <sensor>
    <framequat name="trunk_quat" objtype="site" objname="imu"/>
    <gyro name="trunk_gyro" site="imu"/>
  </sensor>

  <keyframe>
    <!-- nominal stance: thigh horizontal and radial, shank vertical (1.87 m x 2.16 m footprint) -->
    <key name="home" qpos="0 0 0.525 1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
