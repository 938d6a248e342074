<mujoco model="berkeley-insulator">
<!--
  berkeley-insulator (seed 005): the porcelain post insulator on the 1.22 m
  shake table: platform on joint 'table' (roller damping, friction), its actuator
  'table', the load cell, flange and the insulator's chain of hinged segments.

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

  <option timestep="0.0002" integrator="implicitfast"/>

  <worldbody>
    <geom size="3 3 0.1" type="plane" contype="0" conaffinity="0" rgba="0.85 0.85 0.85 1"/>
    <geom size="0.86 0.05 0.04" pos="0 -0.63 0.3" type="box" contype="0" conaffinity="0" rgba="0.25 0.25 0.28 1"/>
    <geom size="0.9099999999999999 0.08 0.05" pos="0 -0.51 0.05" type="box" contype="0" conaffinity="0" rgba="0.4 0.4 0.4 1"/>
    <geom size="0.86 0.05 0.04" pos="0 0.63 0.3" type="box" contype="0" conaffinity="0" rgba="0.25 0.25 0.28 1"/>
    <geom size="0.9099999999999999 0.08 0.05" pos="0 0.51 0.05" type="box" contype="0" conaffinity="0" rgba="0.4 0.4 0.4 1"/>
    <geom name="reaction_block" size="0.15 0.4 0.3" pos="-1.3599999999999999 0 0.3" type="box" contype="0" conaffinity="0" rgba="0.4 0.4 0.4 1"/>
    <body name="table" pos="0 0 0.175">
      <joint name="table" type="slide" damping="2000" frictionloss="1000" axis="1 0 0"/>
      <geom name="platform" size="0.61 0.61 0.075" type="box" contype="0" conaffinity="0" rgba="0.3 0.35 0.45 1" mass="700"/>
      <geom name="actuator" size="0.06 0.3" pos="-0.9099999999999999 0 0" quat="0.707107 0 -0.707107 0" type="cylinder" contype="0" conaffinity="0" rgba="0.7 0.7 0.75 1" mass="0"/>
      <site name="table_acc" pos="0 0 0.075"/>
      <site name="platform"/>
      <body name="insulator_base" pos="0 0 0.075">
        <geom name="flange" size="0.16 0.015" pos="0 0 0.015" type="cylinder" contype="0" conaffinity="0" rgba="0.5 0.5 0.52 1" mass="20"/>
        <site name="load_cell"/>
        <body name="insulator_seg1" pos="0 0 0.03">
          <joint name="insulator_h1" stiffness="458408.350389255" damping="611.4281484910987" axis="0 1 0"/>
          <geom size="0.098 0.229" pos="0 0 0.229" quat="0 1 0 0" type="cylinder" contype="0" conaffinity="0" rgba="0.55 0.33 0.22 1" mass="30"/>
          <geom size="0.1421 0.008" pos="0 0 0.1145" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.55 0.33 0.22 1" mass="0"/>
          <geom size="0.1421 0.008" pos="0 0 0.229" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.55 0.33 0.22 1" mass="0"/>
          <geom size="0.1421 0.008" pos="0 0 0.3435" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.55 0.33 0.22 1" mass="0"/>
          <site name="base_gauge"/>
          <body name="insulator_seg2" pos="0 0 0.458">
            <joint name="insulator_h2" stiffness="4117338.4068062752" damping="933.0804352843018" axis="0 1 0"/>
            <geom size="0.098 0.229" pos="0 0 0.229" quat="0 1 0 0" type="cylinder" contype="0" conaffinity="0" rgba="0.55 0.33 0.22 1" mass="30"/>
            <geom size="0.1421 0.008" pos="0 0 0.1145" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.55 0.33 0.22 1" mass="0"/>
            <geom size="0.1421 0.008" pos="0 0 0.229" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.55 0.33 0.22 1" mass="0"/>
            <geom size="0.1421 0.008" pos="0 0 0.3435" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.55 0.33 0.22 1" mass="0"/>
            <body name="insulator_seg3" pos="0 0 0.458">
              <joint name="insulator_h3" stiffness="4117338.4068062752" damping="933.0804352843018" axis="0 1 0"/>
              <geom size="0.098 0.229" pos="0 0 0.229" quat="0 1 0 0" type="cylinder" contype="0" conaffinity="0" rgba="0.55 0.33 0.22 1" mass="30"/>
              <geom size="0.1421 0.008" pos="0 0 0.1145" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.55 0.33 0.22 1" mass="0"/>
              <geom size="0.1421 0.008" pos="0 0 0.229" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.55 0.33 0.22 1" mass="0"/>
              <geom size="0.1421 0.008" pos="0 0 0.3435" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.55 0.33 0.22 1" mass="0"/>
              <body name="insulator_seg4" pos="0 0 0.458">
                <joint name="insulator_h4" stiffness="4117338.4068062752" damping="933.0804352843018" axis="0 1 0"/>
                <geom size="0.098 0.229" pos="0 0 0.229" quat="0 1 0 0" type="cylinder" contype="0" conaffinity="0" rgba="0.55 0.33 0.22 1" mass="30"/>
                <geom size="0.1421 0.008" pos="0 0 0.1145" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.55 0.33 0.22 1" mass="0"/>
                <geom size="0.1421 0.008" pos="0 0 0.229" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.55 0.33 0.22 1" mass="0"/>
                <geom size="0.1421 0.008" pos="0 0 0.3435" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.55 0.33 0.22 1" mass="0"/>
                <body name="insulator_seg5" pos="0 0 0.458">
                  <joint name="insulator_h5" stiffness="4117338.4068062752" damping="933.0804352843018" axis="0 1 0"/>
                  <geom size="0.098 0.229" pos="0 0 0.229" quat="0 1 0 0" type="cylinder" contype="0" conaffinity="0" rgba="0.55 0.33 0.22 1" mass="30"/>
                  <geom size="0.1421 0.008" pos="0 0 0.1145" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.55 0.33 0.22 1" mass="0"/>
                  <geom size="0.1421 0.008" pos="0 0 0.229" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.55 0.33 0.22 1" mass="0"/>
                  <geom size="0.1421 0.008" pos="0 0 0.3435" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.55 0.33 0.22 1" mass="0"/>
                  <geom name="jaw" size="0.12 0.06 0.05" pos="0 0 0.508" type="box" contype="0" conaffinity="0" rgba="0.75 0.75 0.78 1" mass="25"/>
                  <site name="insulator_top" pos="0 0 0.458"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="table" joint="table" ctrllimited="false" dyntype="integrator" biastype="affine" gainprm="62808584.12698412" biasprm="0 -62808584.12698412"/>
  </actuator>

  <sensor>
    <force site="load_cell" name="load_cell"/>
    <torque site="base_gauge" name="base_moment"/>
    <accelerometer site="insulator_top" name="top_acc"/>
    <jointpos joint="table" name="table_lvdt"/>
    <accelerometer site="table_acc" name="table_acc"/>

    <actuatorfrc actuator="table" name="table_dp"/>
    <torque site="platform" name="holddown"/>
  </sensor>
</mujoco>
