<mujoco model="jhu-4story">
<!--
  jhu-4story (seed 001): storey 1 of a 4-storey shear building on a uniaxial
  shake table, with a force actuator on a reaction frame pushing on floor 1
  through a load cell. Storey: joint 'storey1' (stiffness N/m, damping N.s/m),
  slab 'floor1_slab' (mass kg). Table: joint 'table', platform mass; actuators
  'table' (joint) and 'force' (tendon 'force_piston' = table + storey + load cell).
  Physics step: the lab's 1 kHz loop with five substeps.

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
    <geom size="2 2 0.1" type="plane" contype="0" conaffinity="0" rgba="0.85 0.85 0.85 1"/>
    <body name="table" pos="0 0 0.06">
      <joint name="table" type="slide" damping="200" axis="1 0 0"/>
      <geom name="platform" size="0.45 0.35 0.05" type="box" contype="0" conaffinity="0" rgba="0.3 0.35 0.45 1" mass="150"/>
      <site name="table_acc"/>
      <body name="floor1" pos="0 0 0.6">
        <joint name="storey1" type="slide" stiffness="50000" damping="187" axis="1 0 0"/>
        <geom name="floor1_slab" size="0.3 0.3 0.03" type="box" contype="0" conaffinity="0" rgba="0.75 0.55 0.3 1" mass="70"/>
        <geom size="0.01 0.01 0.27" pos="-0.27 -0.27 -0.3" type="box" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1" mass="0"/>
        <geom size="0.01 0.01 0.27" pos="-0.27 0.27 -0.3" type="box" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1" mass="0"/>
        <geom size="0.01 0.01 0.27" pos="0.27 -0.27 -0.3" type="box" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1" mass="0"/>
        <geom size="0.01 0.01 0.27" pos="0.27 0.27 -0.3" type="box" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1" mass="0"/>
        <site name="floor1_acc"/>
        <body name="ram" pos="0.32 0 0">
          <joint name="load_cell" type="slide" stiffness="50000000" damping="489.8979485566356" axis="1 0 0"/>
          <geom name="ram" size="0.025 0.27999999999999997" pos="0.3 0 0" quat="0.707107 0 -0.707107 0" type="cylinder" contype="0" conaffinity="0" rgba="0.7 0.7 0.75 1" mass="3"/>
        </body>
      </body>
    </body>
    <body name="reaction_frame" pos="0.95 0 0.55">
      <geom size="0.05 0.3 0.55" type="box" contype="0" conaffinity="0" rgba="0.4 0.4 0.4 1" mass="1"/>
    </body>
  </worldbody>

  <tendon>
    <fixed name="force_piston" springlength="0">
      <joint joint="table" coef="1"/>
      <joint joint="storey1" coef="1"/>
      <joint joint="load_cell" coef="1"/>
    </fixed>
  </tendon>

  <actuator>
    <general name="table" joint="table" ctrllimited="false" dyntype="integrator" biastype="affine" gainprm="26880000" biasprm="0 -26880000"/>
    <general name="force" tendon="force_piston" ctrllimited="false" dyntype="integrator" biastype="affine" gainprm="7000000" biasprm="0 -7000000"/>
  </actuator>

  <sensor>
    <accelerometer site="floor1_acc" name="floor1_acc"/>
    <jointpos joint="storey1" name="floor1_lvdt"/>
    <jointpos joint="table" name="table_lvdt"/>
    <accelerometer site="table_acc" name="table_acc"/>

    <actuatorfrc actuator="table" name="table_dp"/>
    <jointpos joint="load_cell" name="load_cell"/>

    <tendonpos tendon="force_piston" name="force_lvdt"/>
  </sensor>
</mujoco>
