<mujoco model="berkeley-insulator-cst">
<!--
  berkeley-insulator, conventional-test rig: the same insulator on a physical
  single-degree-of-freedom support (joint 'support'), in the frame of an ideal
  table (the ground acceleration acts through the apparent gravity).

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

  <option timestep="0.0005" integrator="RK4"/>

  <worldbody>
    <geom size="3 3 0.1" type="plane" contype="0" conaffinity="0" rgba="0.85 0.85 0.85 1"/>
    <body name="support" pos="0 0 2.4">
      <joint name="support" type="slide" stiffness="9629908.828853149" damping="3182.870416456428" axis="1 0 0"/>
      <geom name="support_top" size="0.3 0.3 0.05" type="box" contype="0" conaffinity="0" rgba="0.35 0.45 0.35 1" mass="2630"/>
      <geom name="support_column" size="0.1 0.1 1.2" pos="0 0 -1.2" type="box" contype="0" conaffinity="0" rgba="0.35 0.45 0.35 1" mass="0"/>
      <site name="support_acc" pos="0 0 0.05"/>
      <body name="insulator_base" pos="0 0 0.05">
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

  <sensor>
    <force site="load_cell" name="load_cell"/>
    <torque site="base_gauge" name="base_moment"/>
    <accelerometer site="insulator_top" name="top_acc"/>
    <accelerometer site="support_acc" name="support_acc"/>
    <jointpos joint="support" name="support_lvdt"/>
  </sensor>
</mujoco>
