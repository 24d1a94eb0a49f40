<mujoco model="omni4 scene">
  <include file="omni4.xml"/>

  <!-- Solver choices: README.md, number table. -->
  <option timestep="0.001" integrator="implicitfast" cone="elliptic"/>

  <statistic center="0 0 0.1" extent="1.5"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="120" elevation="-25"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512" height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
             rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5"
              reflectance="0.2"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="groundplane" contype="1"
          conaffinity="1" condim="3" friction="1 0.005 0.0001"/>
  </worldbody>

  <!-- Wheel-floor contact, per wheel: the number of contacts between the wheel's subtree (hub
       and rollers) and the floor. README.md, "Sensors". -->
  <sensor>
    <contact name="wheel1_contact" subtree1="wheel1" geom2="floor" data="found"/>
    <contact name="wheel2_contact" subtree1="wheel2" geom2="floor" data="found"/>
    <contact name="wheel3_contact" subtree1="wheel3" geom2="floor" data="found"/>
    <contact name="wheel4_contact" subtree1="wheel4" geom2="floor" data="found"/>
  </sensor>

  <keyframe>
    <!-- Settled rest height: README.md, number table; every joint but the free joint at 0. -->
    <key name="home" qpos="0 0 0.09975 1 0 0 0"/>
  </keyframe>
</mujoco>
