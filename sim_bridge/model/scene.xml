<!--
  Scene for the boom-constrained biped: robot.xml + floor + light + solver options + the `standing` keyframe.
-->
<mujoco model="walker scene">
  <include file="robot.xml"/>

  <!-- Solver options (timestep 0.5 ms, implicitfast, noslip) are in robot.xml, next to the stiff spring that
       needs them: robot.xml alone at MuJoCo's default 2 ms / Euler diverges within 0.1 s. -->

  <visual>
    <global azimuth="90" elevation="-10"/>
  </visual>

  <worldbody>
    <light name="sun" pos="0 -1 3" dir="0 0.3 -1" directional="true"/>
    <!-- Floor: the only geom the feet collide with (conaffinity 1). friction 1.0 (sliding) as the feet.
         solref 0.005 1 (also on the feet): stiffer than MuJoCo's default 0.02 (1.8 mm of penetration when
         standing) for a hard floor under point feet, and still 10 steps per contact time constant. -->
    <geom name="floor" type="plane" size="0 0 0.05" contype="1" conaffinity="1" friction="1.0" solref="0.005 1"
          rgba="0.8 0.8 0.8 1"/>
  </worldbody>

  <keyframe>
    <!-- Standing on both feet, hips at +-0.15 rad (feet 0.143 m ahead / behind), hip motors off, leg targets 0
         (natural length). A static equilibrium of this model (settles by < 1 um):
         spring: each leg carries the sprung weight (9.58 kg: torso + thighs + carriages) along its axis,
           F = 9.58 * 9.81 / 2 / cos(0.15) = 47.5 N -> spring = F / k0 = 4.76 mm (the rough estimate
           (9.58 + 0.70) * 9.81 / 2 / 10000 = 5.0 mm counts the feet, whose weight goes straight to the floor);
         leg: the position servo yields F / kp = 47.5 / 100000 = 0.475 mm under that load -> leg = -0.000475;
         boom_z = (0.485 + leg - spring) cos(0.15) + 0.01 (foot radius) - 0.24 mm (contact penetration).
         qpos: boom_x boom_z boom_pitch | left_hip left_leg left_spring | right_hip right_leg right_spring;
         ctrl: left_hip right_hip (N*m) | left_leg right_leg (position targets, m). -->
    <key name="standing" qpos="0 0.484141 0  0.15 -0.000475 0.004752  -0.15 -0.000475 0.004752"
         ctrl="0 0 0 0"/>
    <!-- Ready to walk: feet one stride (l_a^iv = 0.30 m) apart, hips at +-0.3181 rad, same load balance
         (F = 9.58 * 9.81 / 2 / cos(0.3181) = 49.5 N: spring 4.95 mm, leg -0.495 mm). Settles by < 4 um.
         The pendulum leans -0.32 rad over the front foot, behind lift-off (-theta_iii = -0.21 rad): the
         gait starts with a double-support kick of the rear leg. -->
    <key name="ready" qpos="0 0.465251 0  0.318127 -0.000495 0.004947  -0.318127 -0.000495 0.004947"
         ctrl="0 0 0 0"/>
  </keyframe>
</mujoco>
