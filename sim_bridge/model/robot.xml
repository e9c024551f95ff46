<!--
  Boom-constrained planar biped (DESIGN §2; seed 1 Table V, values from params/robot.yaml). SI units.
  World frame: x forward, z up. Every hinge turns about -y, so a positive angle is counter-clockwise in the
  x-z plot (gait/kinematics.py): a leg at absolute angle phi points along u(phi) = (sin phi, -cos phi).
  The hip point is the torso origin; the leg length hip -> foot is l = l0 + leg - spring, l0 = 0.485 m.

  Masses (explicit <inertial> everywhere, inertiafromgeom="false": geoms are visual or contact only):
    torso        m_p - m_a = 9.58 - 0.70 = 8.88 kg, CoM at the hip point.
    each leg     m_a = 0.70 kg, CoM on the leg line at r(l) = 0.24 + 0.5 (l - l0) from the hip:
                 thigh (turns with the hip only)      0.35 kg at a = 0.12 m from the hip,
                 carriage (moves with `leg`)          0.01 kg at b = 0.36 m from the hip at l = l0,
                 foot link (moves with leg - spring)  0.34 kg at b = 0.36 m (0.125 m above the foot point),
                 r(l0) = (0.35 * 0.12 + 0.35 * 0.36) / 0.70 = 0.24 m; the lower 0.35 kg moves with the leg
                 extension, so dr/d(leg) = 0.35 / 0.70 = 0.5 exactly and dr/d(-spring) = 0.34 / 0.70 = 0.486.
    (MuJoCo refuses a massless moving body, hence the 0.01 kg carriage; armature on the leg joint adds the
    reflected screw/motor inertia, see class "leg".) The boom itself is massless (not in seed 1's model).
  Total mass 8.88 + 2 * 0.70 = 10.28 kg = m_p + m_a.

  Contact: only the foot spheres collide (contype 1, conaffinity 0) and only with the floor (scene.xml,
  conaffinity 1); feet never touch each other and the visual geoms collide with nothing.
-->
<mujoco model="walker">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>

  <!-- timestep 0.5 ms: the stiffest physical mode is the series spring, k0 = 10 kN/m on the 0.34 kg foot
       link: natural period 2 pi sqrt(0.34 / 10000) = 37 ms, resolved with ~70 steps per period (the
       carriage mode, 0.06 kg on 30 kN/m, has 9 ms: still ~18 steps). implicitfast: the spring damping
       (500 N*s/m) and the leg actuators' kv (500 N*s/m) are stiff dampers; implicitfast integrates joint damping
       and actuator velocity gains implicitly (it skips the Coriolis derivatives, negligible at these speeds).
       Newton solver (default) with pyramidal cones: two point feet, converges in a few iterations.
       noslip_iterations 5: MuJoCo's soft friction otherwise lets a loaded foot creep (standing on feet
       0.29 m apart, the legs splay by 0.15 rad in 4 s in scene.xml); the noslip pass removes that drift. -->
  <option timestep="0.0005" integrator="implicitfast" solver="Newton" cone="pyramidal" noslip_iterations="5"/>

  <default>
    <default class="walker">
      <geom contype="0" conaffinity="0" group="2" rgba="0.6 0.6 0.65 1"/>
      <site group="4" size="0.01"/>

      <!-- Hip pitch: positive = foot forward. Motor torque limit from the actuator (18 N*m). -->
      <default class="hip">
        <joint type="hinge" axis="0 -1 0" range="-1.2 1.2" damping="0.01"/>
        <motor gear="1" ctrlrange="-18 18" forcerange="-18 18"/>
      </default>

      <!-- Prismatic leg actuator = forced displacement l_f of the spring base; positive extends the leg.
           Range -0.155..0.045 m = leg length 0.33..0.53 m at zero spring deflection. The bridge integrates
           a velocity command into the position target. armature 0.05 kg: reflected screw/motor inertia; it
           also slows the carriage mode (kp + k0 = 110 kN/m on 0.06 kg: omega = 1354 rad/s, omega * dt = 0.68)
           so the 0.5 ms step still resolves it. kp = 100 kN/m: a ball-screw stiff next to the 10 kN/m spring
           (1 mm of servo yield under the body's weight). At 20 kN/m the servo would be a second spring in
           series (6.7 kN/m together) and the stance leg 5 mm shorter than the model of seed 1 assumes --
           enough to walk at 0.49 m/s for a 0.30 m/s target. kv = 500 N*s/m on 0.06 kg would need dt < 0.24 ms if explicit;
           implicitfast integrates actuator kv and joint damping implicitly. -->
      <default class="leg">
        <joint type="slide" axis="0 0 -1" range="-0.155 0.045" armature="0.05"/>
        <position kp="100000" kv="500" ctrlrange="-0.155 0.045"/>
      </default>

      <!-- Passive series spring: the foot link slides on the carriage. Axis +z of the leg frame, so a
           positive value moves the foot toward the hip = compression SHORTENS the leg. springref 0 =
           unloaded; k0 = 10000 N/m, c0 = 500 N*s/m (Table IV); hard stops at 0 and 0.08 m. -->
      <default class="spring">
        <joint type="slide" axis="0 0 1" range="0 0.08" stiffness="10000" damping="500" springref="0"/>
      </default>

      <!-- Point foot: a small sphere whose centre is the foot point. condim 3 = sliding friction only. -->
      <default class="foot">
        <geom type="sphere" size="0.01" contype="1" conaffinity="0" condim="3" friction="1.0" solref="0.005 1"
              group="1" rgba="0.2 0.2 0.2 1"/>
      </default>

      <default class="boom">
        <joint type="slide" damping="0"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- Torso carried by the boom. boom_z's ref makes qpos(boom_z) the absolute hip height (body at z = 0.485
         when qpos = ref); boom_x is the hip x. -->
    <body name="torso" childclass="walker" pos="0 0 0.485">
      <joint name="boom_x" class="boom" axis="1 0 0"/>
      <joint name="boom_z" class="boom" axis="0 0 1" ref="0.485"/>
      <!-- The boom holds the pitch: a very stiff, damped torsional spring (20 kN*m/rad, 200 N*m*s/rad; an
           18 N*m hip torque tilts the torso by < 1 mrad). Free pitch = set stiffness and damping to 0. -->
      <joint name="boom_pitch" type="hinge" axis="0 -1 0" stiffness="20000" damping="200"/>
      <inertial pos="0 0 0" mass="8.88" diaginertia="0.12 0.10 0.06"/>
      <geom name="torso" type="box" size="0.08 0.1 0.06" pos="0 0 0.07" rgba="0.3 0.45 0.7 1"/>
      <site name="imu" pos="0 0 0"/>
      <site name="hip" pos="0 0 0"/>

      <!-- Legs: y offsets only separate them in the viewer; with no roll/yaw dofs they do not enter the
           planar dynamics, and both hips are the torso origin in x-z. -->
      <body name="left_thigh" pos="0 0.06 0">
        <joint name="left_hip" class="hip"/>
        <inertial pos="0 0 -0.12" mass="0.35" diaginertia="0.0019 0.0019 0.00005"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.25" size="0.02"/>
        <body name="left_shin">
          <joint name="left_leg" class="leg"/>
          <inertial pos="0 0 -0.36" mass="0.01" diaginertia="1e-5 1e-5 1e-6"/>
          <geom type="capsule" fromto="0 0 -0.29 0 0 -0.43" size="0.015" rgba="0.5 0.5 0.5 1"/>
          <body name="left_foot" pos="0 0 -0.485">
            <joint name="left_spring" class="spring"/>
            <inertial pos="0 0 0.125" mass="0.34" diaginertia="0.0015 0.0015 0.00004"/>
            <geom type="capsule" fromto="0 0 0.01 0 0 0.22" size="0.01" rgba="0.7 0.3 0.3 1"/>
            <geom name="left_foot" class="foot"/>
            <site name="left_foot" pos="0 0 0"/>
          </body>
        </body>
      </body>

      <body name="right_thigh" pos="0 -0.06 0">
        <joint name="right_hip" class="hip"/>
        <inertial pos="0 0 -0.12" mass="0.35" diaginertia="0.0019 0.0019 0.00005"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.25" size="0.02"/>
        <body name="right_shin">
          <joint name="right_leg" class="leg"/>
          <inertial pos="0 0 -0.36" mass="0.01" diaginertia="1e-5 1e-5 1e-6"/>
          <geom type="capsule" fromto="0 0 -0.29 0 0 -0.43" size="0.015" rgba="0.5 0.5 0.5 1"/>
          <body name="right_foot" pos="0 0 -0.485">
            <joint name="right_spring" class="spring"/>
            <inertial pos="0 0 0.125" mass="0.34" diaginertia="0.0015 0.0015 0.00004"/>
            <geom type="capsule" fromto="0 0 0.01 0 0 0.22" size="0.01" rgba="0.3 0.3 0.7 1"/>
            <geom name="right_foot" class="foot"/>
            <site name="right_foot" pos="0 0 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="left_hip" joint="left_hip" class="hip"/>
    <motor name="right_hip" joint="right_hip" class="hip"/>
    <position name="left_leg" joint="left_leg" class="leg"/>
    <position name="right_leg" joint="right_leg" class="leg"/>
  </actuator>

  <sensor>
    <jointpos name="boom_x_pos" joint="boom_x"/>
    <jointvel name="boom_x_vel" joint="boom_x"/>
    <jointpos name="boom_z_pos" joint="boom_z"/>
    <jointvel name="boom_z_vel" joint="boom_z"/>
    <jointpos name="boom_pitch_pos" joint="boom_pitch"/>
    <jointvel name="boom_pitch_vel" joint="boom_pitch"/>
    <jointpos name="left_hip_pos" joint="left_hip"/>
    <jointvel name="left_hip_vel" joint="left_hip"/>
    <jointpos name="left_leg_pos" joint="left_leg"/>
    <jointvel name="left_leg_vel" joint="left_leg"/>
    <jointpos name="left_spring_pos" joint="left_spring"/>
    <jointvel name="left_spring_vel" joint="left_spring"/>
    <jointpos name="right_hip_pos" joint="right_hip"/>
    <jointvel name="right_hip_vel" joint="right_hip"/>
    <jointpos name="right_leg_pos" joint="right_leg"/>
    <jointvel name="right_leg_vel" joint="right_leg"/>
    <jointpos name="right_spring_pos" joint="right_spring"/>
    <jointvel name="right_spring_vel" joint="right_spring"/>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_accel" site="imu"/>
  </sensor>
</mujoco>
