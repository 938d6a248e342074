<mujoco model="storey-on-table-unified">
<!--
  Storey 2 of a four-storey frame on a shake table, an actuator on a reaction frame
  pushing floor 2 through a series spring (the ram on the joint 'load_cell').
  Storey 1 and storeys 3-4 are computed (the lab file's [substructure]).

  The columns are the spring-dashpot actuator 'columns' on the storey's joint
  (gainprm 0, biastype affine, biasprm 0 -k -c): its actuatorfrc is the measured
  storey shear, -(k x + c v). The oil columns are integrator actuators (gainprm k_h,
  biasprm 0 -k_h; ctrl = piston-rate command, m/s). Joint positions are relative to
  the parent body; units SI. Opens in MuJoCo's viewer as it is.
-->
  <compiler angle="radian"/>

  <option timestep="0.0002" integrator="implicitfast"/>

  <worldbody>
    <geom size="2 2 0.1" type="plane" contype="0" conaffinity="0" rgba="0.85 0.85 0.85 1"/>
    <body name="table" pos="0 0 0.06">
      <joint name="table" type="slide" damping="100" axis="1 0 0"/>
      <geom name="platform" size="0.4 0.3 0.05" type="box" contype="0" conaffinity="0" rgba="0.3 0.35 0.45 1" mass="100"/>
      <site name="table_acc"/>
      <body name="floor2" pos="0 0 0.55">
        <joint name="storey2" type="slide" axis="1 0 0"/>
        <geom name="floor2_slab" size="0.25 0.25 0.03" type="box" contype="0" conaffinity="0" rgba="0.75 0.55 0.3 1" mass="50"/>
        <geom size="0.01 0.01 0.25" pos="-0.22 -0.22 -0.27" type="box" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1" mass="0"/>
        <geom size="0.01 0.01 0.25" pos="-0.22 0.22 -0.27" type="box" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1" mass="0"/>
        <geom size="0.01 0.01 0.25" pos="0.22 -0.22 -0.27" type="box" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1" mass="0"/>
        <geom size="0.01 0.01 0.25" pos="0.22 0.22 -0.27" type="box" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1" mass="0"/>
        <site name="floor2_acc"/>
        <body name="ram" pos="0.27 0 0">
          <joint name="load_cell" type="slide" stiffness="20000" damping="8" axis="1 0 0"/>
          <geom name="ram" size="0.02 0.25" pos="0.27 0 0" quat="0.707107 0 -0.707107 0" type="cylinder" contype="0" conaffinity="0" rgba="0.7 0.7 0.75 1" mass="2"/>
        </body>
      </body>
    </body>
    <body name="reaction_frame" pos="0.85 0 0.5">
      <geom size="0.05 0.3 0.5" type="box" contype="0" conaffinity="0" rgba="0.4 0.4 0.4 1" mass="1"/>
    </body>
  </worldbody>

  <tendon>
    <fixed name="actuator_piston" springlength="0">
      <joint joint="table" coef="1"/>
      <joint joint="storey2" coef="1"/>
      <joint joint="load_cell" coef="1"/>
    </fixed>
  </tendon>

  <actuator>
    <general name="columns" joint="storey2" ctrllimited="false" biastype="affine" gainprm="0" biasprm="0 -50000 -350"/>
    <general name="table" joint="table" ctrllimited="false" dyntype="integrator" biastype="affine" gainprm="26880000" biasprm="0 -26880000"/>
    <general name="actuator" tendon="actuator_piston" ctrllimited="false" dyntype="integrator" biastype="affine" gainprm="2520000" biasprm="0 -2520000"/>
  </actuator>

  <sensor>
    <accelerometer site="floor2_acc" name="floor2_acc"/>
    <jointpos joint="storey2" name="storey2_lvdt"/>
    <actuatorfrc actuator="columns" name="storey2_shear"/>
    <jointpos joint="table" name="table_lvdt"/>
    <accelerometer site="table_acc" name="table_acc"/>
    <actuatorfrc actuator="table" name="table_dp"/>
    <jointpos joint="load_cell" name="load_cell"/>
    <tendonpos tendon="actuator_piston" name="actuator_lvdt"/>
    <tendonvel tendon="actuator_piston" name="actuator_vel"/>
    <actuatorfrc actuator="actuator" name="actuator_dp"/>
  </sensor>
</mujoco>
