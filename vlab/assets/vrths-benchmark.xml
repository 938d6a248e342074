<mujoco model="vrths-benchmark">
<!--
  vrths-benchmark (seed 003): the benchmark's physical specimen — mass, spring
  and dashpot on joint 'specimen' — driven by the servo-hydraulic actuator
  'actuator' from a reaction wall; sensors 'lvdt' and 'load_cell'.

  Opens in MuJoCo's viewer as it is: python -m mujoco.viewer, option mjcf=FILE (the
  option's two leading dashes cannot be written inside an XML comment), or
  python -c "import mujoco.viewer; mujoco.viewer.launch_from_path('FILE')".
  The oil columns are integrator actuators (ctrl = piston-rate command, m/s, set by
  vlab's servo-valve model); joint positions are relative to the parent body.
  Units SI. What this file says is the specimen: the parameters of vlab's set option
  (set KEY=VALUE) edit it through MjSpec, attribute by attribute, and nothing else
  overrides it.
-->
  <compiler angle="radian"/>

  <option timestep="6.103515625e-05" integrator="implicitfast"/>

  <worldbody>
    <geom size="1.5 1 0.1" type="plane" contype="0" conaffinity="0" rgba="0.85 0.85 0.85 1"/>
    <geom name="reaction_wall" size="0.05 0.3 0.35" pos="-0.75 0 0.35" type="box" contype="0" conaffinity="0" rgba="0.4 0.4 0.4 1"/>
    <geom name="specimen_support" size="0.05 0.3 0.35" pos="0.55 0 0.35" type="box" contype="0" conaffinity="0" rgba="0.4 0.4 0.4 1"/>
    <geom name="cylinder" size="0.06 0.2" pos="-0.5 0 0.3" quat="0.707107 0 -0.707107 0" type="cylinder" contype="0" conaffinity="0" rgba="0.25 0.35 0.55 1"/>
    <body name="specimen" pos="0 0 0.3">
      <joint name="specimen" type="slide" stiffness="1190000" damping="114.22086714782024" axis="1 0 0"/>
      <geom name="specimen_block" size="0.08 0.08 0.08" type="box" contype="0" conaffinity="0" rgba="0.75 0.55 0.3 1" mass="29.13"/>
      <geom name="rod" size="0.015 0.16" pos="-0.24000000000000002 0 0" quat="0.707107 0 -0.707107 0" type="cylinder" contype="0" conaffinity="0" rgba="0.7 0.7 0.75 1" mass="0"/>
      <geom name="spring" size="0.02 0.21" pos="0.29 0 0" quat="0.707107 0 -0.707107 0" type="cylinder" contype="0" conaffinity="0" rgba="0.2 0.6 0.3 1" mass="0"/>
    </body>
  </worldbody>

  <actuator>
    <general name="actuator" joint="specimen" ctrllimited="false" dyntype="integrator" biastype="affine" gainprm="4229700" biasprm="0 -4229700"/>
  </actuator>

  <sensor>
    <jointpos joint="specimen" name="lvdt"/>

    <actuatorfrc actuator="actuator" name="load_cell"/>
  </sensor>
</mujoco>
