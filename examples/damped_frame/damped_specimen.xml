<mujoco model="damped-two-storey-specimen">
  <!--
    The physical specimen of examples/damped_frame: the lower two storeys of a four-storey frame
    (the specimen of examples/two_actuator_frame), pushed by two servo-hydraulic actuators on a
    reaction wall, one at each floor. The lab file puts two MR dampers on it ([[device]] tables):
    one across each storey (joints "storey1" and "storey2"; a fixed tendon would do as well).
    vlab applies their forces as generalised forces on the joints; nothing in this file models
    them.

    Coordinates. "storey1" is floor 1's slide relative to the ground, "storey2" is floor 2's slide
    relative to floor 1; the fixed tendon "floor2" = storey1 + storey2 is floor 2's absolute
    displacement, which actuator 2 imposes. Joint stiffness 1.4e6 N/m (the columns), damping
    1e4 N·s/m; 50 kg floors (the moving part of the physical frame).

    Actuators. "act1" and "act2" are the oil columns: integrator actuators (ctrl = piston rate,
    m/s) of stiffness k_h = 4 beta A^2 / V = 2.24e7 N/m (gainprm = k_h, biasprm = "0 -k_h").
    vlab adds one LVDT and one load cell per channel. Units SI.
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
