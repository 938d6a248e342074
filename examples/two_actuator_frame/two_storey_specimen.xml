<mujoco model="two-storey-specimen">
  <!--
    The physical specimen of examples/two_actuator_frame: the lower two storeys of a four-storey
    frame, built at full scale in the lab on the strong floor and pushed by two servo-hydraulic
    actuators on a reaction wall (one at each floor). The storeys above are computed.

    Coordinates. The storeys stand on each other: "storey1" is floor 1's slide relative to the
    ground, "storey2" is floor 2's slide relative to floor 1 (the storey drift). Each joint's
    stiffness is that storey's columns (1.4e6 N/m) and its damping the storey's viscous damper
    (1e4 N·s/m: the frame is a damped frame); each floor's mass (kg) is the moving part of the
    physical frame (its beam and the actuator's swivel). Floor 2's absolute
    displacement is the fixed tendon "floor2" = storey1 + storey2: actuator 2 pushes along it.

    Actuators. "act1" (on joint storey1) and "act2" (on tendon floor2) are the oil columns:
    integrator actuators (ctrl = piston rate, m/s) whose stiffness is
      k_h = 4 beta A^2 / V = 4 × 1.4e9 Pa × (2e-3 m2)^2 / 1e-3 m3 = 2.24e7 N/m,
    i.e. gainprm = k_h and biasprm = "0 -k_h". With the 50 kg floors the oil-column mode is
    sqrt((k_h + 2.8e6 N/m) / 50 kg) ≈ 710 rad/s (113 Hz): well above the frame's modes (1.6–8.2 Hz)
    and above the servo crossover (200 rad/s). The dampers damp that mode (zeta ≈ 0.14); with
    2e3 N·s/m only (zeta ≈ 0.03) the two servo loops oscillate at it: keep the specimen's damping,
    or lower kp, when you edit the file.

    vlab adds one LVDT (joint or tendon position) and one load cell (actuator force) per channel.
    Opens in MuJoCo's viewer as it is: python -m mujoco.viewer --mjcf two_storey_specimen.xml
    Units SI. Edit a stiffness or a mass below and vlab's reference simulation follows.
  -->
  <option timestep="0.0002" integrator="implicitfast"/>

  <worldbody>
    <geom name="strong_floor" type="plane" size="3 2 0.1" contype="0" conaffinity="0" rgba="0.85 0.85 0.85 1"/>
    <geom name="reaction_wall" type="box" pos="-1.6 0 1.2" size="0.15 0.6 1.2" contype="0" conaffinity="0" rgba="0.4 0.4 0.4 1"/>
    <geom name="cylinder1" type="cylinder" fromto="-1.45 0 1.0 -0.9 0 1.0" size="0.07" contype="0" conaffinity="0" rgba="0.25 0.35 0.55 1"/>
    <geom name="cylinder2" type="cylinder" fromto="-1.45 0 2.0 -0.9 0 2.0" size="0.07" contype="0" conaffinity="0" rgba="0.25 0.35 0.55 1"/>
    <body name="floor1" pos="0 0 1.0">
      <joint name="storey1" type="slide" axis="1 0 0" stiffness="1400000" damping="10000"/>
      <geom name="beam1" type="box" size="0.6 0.3 0.05" mass="50" contype="0" conaffinity="0" rgba="0.75 0.55 0.3 1"/>
      <geom name="columns1" type="capsule" fromto="0.55 0 0 0.55 0 -1.0" size="0.03" mass="0" contype="0" conaffinity="0" rgba="0.2 0.6 0.3 1"/>
      <geom name="columns1b" type="capsule" fromto="-0.55 0 0 -0.55 0 -1.0" size="0.03" mass="0" contype="0" conaffinity="0" rgba="0.2 0.6 0.3 1"/>
      <body name="floor2" pos="0 0 1.0">
        <joint name="storey2" type="slide" axis="1 0 0" stiffness="1400000" damping="10000"/>
        <geom name="beam2" type="box" size="0.6 0.3 0.05" mass="50" contype="0" conaffinity="0" rgba="0.75 0.55 0.3 1"/>
        <geom name="columns2" type="capsule" fromto="0.55 0 0 0.55 0 -1.0" size="0.03" mass="0" contype="0" conaffinity="0" rgba="0.2 0.6 0.3 1"/>
        <geom name="columns2b" type="capsule" fromto="-0.55 0 0 -0.55 0 -1.0" size="0.03" mass="0" contype="0" conaffinity="0" rgba="0.2 0.6 0.3 1"/>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- floor 2's displacement relative to the ground: what actuator 2 imposes -->
    <fixed name="floor2">
      <joint joint="storey1" coef="1"/>
      <joint joint="storey2" coef="1"/>
    </fixed>
  </tendon>

  <actuator>
    <general name="act1" joint="storey1" dyntype="integrator" gainprm="22400000" biastype="affine" biasprm="0 -22400000"/>
    <general name="act2" tendon="floor2" dyntype="integrator" gainprm="22400000" biastype="affine" biasprm="0 -22400000"/>
  </actuator>
</mujoco>
