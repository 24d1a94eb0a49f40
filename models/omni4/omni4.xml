<!-- omni4: the paper's four-omniwheel robot (MuJoCo 4.x). Frames, signs and the source of every
     number: README.md ("Frames and signs", "Where every number comes from"). -->
<mujoco model="omni4">
  <compiler angle="degree" autolimits="true"/>

  <default>
    <default class="omni4">
      <default class="wheel">
        <!-- damping = Fv, armature = rotor inertia: README.md, number table. -->
        <joint type="hinge" axis="0 0 1" damping="1.86" armature="0.0065"/>
        <!-- Table I motor; control = terminal voltage [V]: README.md, number table. -->
        <dcmotor gear="22" motorconst="0.0259 0.0259" resistance="0.611" ctrlrange="-24 24"/>
      </default>
      <default class="roller">
        <joint type="hinge" axis="0 1 0" damping="1e-4" armature="1e-6"/>
        <!-- Floor-only collision and the hand-tuned contact: README.md, "Rollers". -->
        <geom type="ellipsoid" size="0.01 0.033 0.01" mass="0.02" contype="0" conaffinity="1"
              condim="3" friction="1 0.005 0.0001" solref="0.004 1" solimp="0.95 0.99 0.001"
              group="3" rgba="0.15 0.15 0.15 1"/>
      </default>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="collision">
        <!-- Touches the floor only if the robot tips: README.md, "Rollers". -->
        <geom contype="0" conaffinity="1" group="3" density="0"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="chassis" rgba="0.20 0.45 0.75 1"/>
    <material name="hub" rgba="0.75 0.75 0.78 1"/>
    <material name="marker" rgba="0.90 0.30 0.10 1"/>
  </asset>

  <worldbody>
    <body name="base" childclass="omni4" pos="0 0 0.1">
      <freejoint name="base_joint"/>
      <!-- Chassis mass, inertia and COM offset: README.md, number table. -->
      <inertial pos="0.003855 0 0.05" mass="18.92" diaginertia="0.1468 0.1468 0.2734"/>
      <geom name="chassis" class="visual" type="cylinder" size="0.17 0.04" pos="0 0 0.05"
            material="chassis"/>
      <geom name="chassis_collision" class="collision" type="cylinder" size="0.17 0.04"
            pos="0 0 0.05"/>
      <geom name="heading" class="visual" type="box" size="0.06 0.01 0.005" pos="0.1 0 0.095"
            material="marker"/>
      <site name="imu" pos="0 0 0" size="0.01"/>

      <!-- Wheel frames (z = axle towards the centre, x down): README.md, "Frames and signs". -->
      <body name="wheel1" pos="0.159099 0.159099 0" xyaxes="0 0 -1 0.707107 -0.707107 0">
        <joint name="wheel1_joint" class="wheel"/>
        <geom name="wheel1_hub" class="visual" type="cylinder" size="0.08 0.022" mass="0.7"
              material="hub"/>
        <replicate count="8" euler="0 0 45" sep="_">
          <body name="wheel1_rollerA" pos="0.09 0 0.012">
            <joint name="wheel1_rollerA_joint" class="roller"/>
            <geom name="wheel1_rollerA" class="roller"/>
          </body>
          <body name="wheel1_rollerB" pos="0.083149 0.034442 -0.012" euler="0 0 22.5">
            <joint name="wheel1_rollerB_joint" class="roller"/>
            <geom name="wheel1_rollerB" class="roller"/>
          </body>
        </replicate>
      </body>

      <body name="wheel2" pos="-0.194856 0.1125 0" xyaxes="0 0 -1 0.5 0.866025 0">
        <joint name="wheel2_joint" class="wheel"/>
        <geom name="wheel2_hub" class="visual" type="cylinder" size="0.08 0.022" mass="0.7"
              material="hub"/>
        <replicate count="8" euler="0 0 45" sep="_">
          <body name="wheel2_rollerA" pos="0.09 0 0.012">
            <joint name="wheel2_rollerA_joint" class="roller"/>
            <geom name="wheel2_rollerA" class="roller"/>
          </body>
          <body name="wheel2_rollerB" pos="0.083149 0.034442 -0.012" euler="0 0 22.5">
            <joint name="wheel2_rollerB_joint" class="roller"/>
            <geom name="wheel2_rollerB" class="roller"/>
          </body>
        </replicate>
      </body>

      <body name="wheel3" pos="-0.194856 -0.1125 0" xyaxes="0 0 -1 -0.5 0.866025 0">
        <joint name="wheel3_joint" class="wheel"/>
        <geom name="wheel3_hub" class="visual" type="cylinder" size="0.08 0.022" mass="0.7"
              material="hub"/>
        <replicate count="8" euler="0 0 45" sep="_">
          <body name="wheel3_rollerA" pos="0.09 0 0.012">
            <joint name="wheel3_rollerA_joint" class="roller"/>
            <geom name="wheel3_rollerA" class="roller"/>
          </body>
          <body name="wheel3_rollerB" pos="0.083149 0.034442 -0.012" euler="0 0 22.5">
            <joint name="wheel3_rollerB_joint" class="roller"/>
            <geom name="wheel3_rollerB" class="roller"/>
          </body>
        </replicate>
      </body>

      <body name="wheel4" pos="0.159099 -0.159099 0" xyaxes="0 0 -1 -0.707107 -0.707107 0">
        <joint name="wheel4_joint" class="wheel"/>
        <geom name="wheel4_hub" class="visual" type="cylinder" size="0.08 0.022" mass="0.7"
              material="hub"/>
        <replicate count="8" euler="0 0 45" sep="_">
          <body name="wheel4_rollerA" pos="0.09 0 0.012">
            <joint name="wheel4_rollerA_joint" class="roller"/>
            <geom name="wheel4_rollerA" class="roller"/>
          </body>
          <body name="wheel4_rollerB" pos="0.083149 0.034442 -0.012" euler="0 0 22.5">
            <joint name="wheel4_rollerB_joint" class="roller"/>
            <geom name="wheel4_rollerB" class="roller"/>
          </body>
        </replicate>
      </body>
    </body>
  </worldbody>

  <actuator>
    <dcmotor name="wheel1" class="wheel" joint="wheel1_joint"/>
    <dcmotor name="wheel2" class="wheel" joint="wheel2_joint"/>
    <dcmotor name="wheel3" class="wheel" joint="wheel3_joint"/>
    <dcmotor name="wheel4" class="wheel" joint="wheel4_joint"/>
  </actuator>

  <sensor>
    <jointvel name="wheel1_speed" joint="wheel1_joint"/>
    <jointvel name="wheel2_speed" joint="wheel2_joint"/>
    <jointvel name="wheel3_speed" joint="wheel3_joint"/>
    <jointvel name="wheel4_speed" joint="wheel4_joint"/>
  </sensor>
</mujoco>
