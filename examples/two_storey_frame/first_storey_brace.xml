<mujoco model="first-storey-brace">
  <!--
    The physical specimen of examples/two_storey_frame: the damped brace of the first storey of a
    two-storey frame, tested alone. Its head moves on the slide joint "specimen" (the brace's
    axial stiffness and damping are the joint's stiffness and damping; the head and the moving
    half of the brace are the body's mass). A servo-hydraulic actuator on the reaction wall
    imposes the first floor's displacement on it: "actuator" is its oil column, an integrator
    actuator (ctrl = piston rate, m/s) of stiffness k_h = 4 beta A^2 / V = 5.6e6 N/m
    (A = 1e-3 m2, V = 1e-3 m3, beta = 1.4 GPa).

    Opens in MuJoCo's viewer as it is: python -m mujoco.viewer, option mjcf=first_storey_brace.xml
    (the option's two leading dashes cannot be written inside an XML comment), or
    python -c "import mujoco.viewer; mujoco.viewer.launch_from_path('first_storey_brace.xml')".
    Units SI. Edit the stiffness below and vlab's reference simulation follows.
  -->
  <option timestep="0.0002" integrator="implicitfast"/>

  <worldbody>
    <geom name="strong_floor" type="plane" size="2 2 0.1" contype="0" conaffinity="0" rgba="0.85 0.85 0.85 1"/>
    <geom name="reaction_wall" type="box" pos="-1.1 0 0.6" size="0.1 0.5 0.6" contype="0" conaffinity="0" rgba="0.4 0.4 0.4 1"/>
    <geom name="cylinder" type="cylinder" fromto="-1.0 0 0.5 -0.45 0 0.5" size="0.06" contype="0" conaffinity="0" rgba="0.25 0.35 0.55 1"/>
    <body name="brace_head" pos="0 0 0.5">
      <joint name="specimen" type="slide" axis="1 0 0" stiffness="400000" damping="4000"/>
      <geom name="head" type="box" size="0.1 0.1 0.1" mass="10" contype="0" conaffinity="0" rgba="0.75 0.55 0.3 1"/>
      <geom name="rod" type="cylinder" fromto="-0.45 0 0 -0.1 0 0" size="0.02" mass="0" contype="0" conaffinity="0" rgba="0.7 0.7 0.75 1"/>
      <geom name="brace" type="capsule" fromto="0.1 0 0 0.9 0 -0.5" size="0.03" mass="0" contype="0" conaffinity="0" rgba="0.2 0.6 0.3 1"/>
    </body>
  </worldbody>

  <actuator>
    <general name="actuator" joint="specimen" dyntype="integrator" gainprm="5600000" biastype="affine" biasprm="0 -5600000"/>
  </actuator>

  <sensor>
    <jointpos name="lvdt" joint="specimen"/>
    <actuatorfrc name="load_cell" actuator="actuator"/>
  </sensor>
</mujoco>
