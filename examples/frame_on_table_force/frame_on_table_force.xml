<mujoco model="frame-on-table-force">
<!--
  Storeys 1-2 of a four-storey frame on a uniaxial shake table, with a force-controlled
  actuator on a reaction frame pushing floor 2 (vlab lab kind "shake-table",
  partition type "force"; storeys 3-4 are computed, see frame_on_table_force.toml).

  * the table: body 'table' on the slide joint 'table' (rollers: 2000 N.s/m), platform
    800 kg, oil column 'table' (k_h = 1.1e8 N/m: A = 7.0e-3 m2, V = 2.5 l); with the 600 kg
    of frame on it the oil-column mode is about 44 Hz;
  * the specimen: storeys on chained slide joints 'storey1', 'storey2' (6e5 N/m,
    1200 N.s/m each), floors 300 kg;
  * the force actuator 'force': an oil column (k_h = 8.0e6 N/m: A = 1.2e-3 m2, V = 1 l)
    on the fixed tendon 'force_piston' = table + storey1 + storey2, i.e. the absolute
    position of floor 2 relative to the reaction frame on the strong floor. Its load cell
    is the force it applies ('force_load_cell', the ram's mass neglected) and its LVDT's
    velocity 'force_vel' feeds the velocity compensation of the force loop;
  * sensors: table LVDT, accelerometer and oil-column force, floor accelerometers.

  Opens in MuJoCo's viewer as it is: python -m mujoco.viewer --mjcf frame_on_table_force.xml
-->
  <option timestep="0.0002" integrator="implicitfast"/>

  <worldbody>
    <geom type="plane" size="3 3 0.1" contype="0" conaffinity="0" rgba="0.85 0.85 0.85 1"/>
    <geom name="reaction_frame" type="box" size="0.1 0.5 1.0" pos="1.3 0 1.0" contype="0" conaffinity="0" rgba="0.4 0.4 0.4 1"/>
    <body name="table" pos="0 0 0.1">
      <joint name="table" type="slide" axis="1 0 0" damping="2000"/>
      <geom name="platform" type="box" size="0.75 0.75 0.05" mass="800" contype="0" conaffinity="0" rgba="0.3 0.35 0.45 1"/>
      <site name="table_acc" pos="0 0 0.05"/>
      <body name="floor1" pos="0 0 0.85">
        <joint name="storey1" type="slide" axis="1 0 0" stiffness="600000" damping="1200"/>
        <geom name="slab1" type="box" size="0.4 0.4 0.03" mass="300" contype="0" conaffinity="0" rgba="0.75 0.55 0.3 1"/>
        <geom type="box" size="0.015 0.015 0.38" pos="-0.37 -0.37 -0.4" mass="0" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1"/>
        <geom type="box" size="0.015 0.015 0.38" pos="0.37 -0.37 -0.4" mass="0" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1"/>
        <geom type="box" size="0.015 0.015 0.38" pos="-0.37 0.37 -0.4" mass="0" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1"/>
        <geom type="box" size="0.015 0.015 0.38" pos="0.37 0.37 -0.4" mass="0" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1"/>
        <site name="floor1_acc"/>
        <body name="floor2" pos="0 0 0.8">
          <joint name="storey2" type="slide" axis="1 0 0" stiffness="600000" damping="1200"/>
          <geom name="slab2" type="box" size="0.4 0.4 0.03" mass="300" contype="0" conaffinity="0" rgba="0.75 0.55 0.3 1"/>
          <geom type="box" size="0.015 0.015 0.38" pos="-0.37 -0.37 -0.4" mass="0" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1"/>
          <geom type="box" size="0.015 0.015 0.38" pos="0.37 -0.37 -0.4" mass="0" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1"/>
          <geom type="box" size="0.015 0.015 0.38" pos="-0.37 0.37 -0.4" mass="0" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1"/>
          <geom type="box" size="0.015 0.015 0.38" pos="0.37 0.37 -0.4" mass="0" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1"/>
          <geom name="ram" type="cylinder" size="0.03" fromto="0.42 0 0 1.2 0 0" mass="0" contype="0" conaffinity="0" rgba="0.7 0.7 0.75 1"/>
          <site name="floor2_acc"/>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <fixed name="force_piston">
      <joint joint="table" coef="1"/>
      <joint joint="storey1" coef="1"/>
      <joint joint="storey2" coef="1"/>
    </fixed>
  </tendon>

  <actuator>
    <general name="table" joint="table" ctrllimited="false" dyntype="integrator" gainprm="1.1e8" biastype="affine" biasprm="0 -1.1e8"/>
    <general name="force" tendon="force_piston" ctrllimited="false" dyntype="integrator" gainprm="8.0e6" biastype="affine" biasprm="0 -8.0e6"/>
  </actuator>

  <sensor>
    <jointpos name="table_lvdt" joint="table"/>
    <accelerometer name="table_acc" site="table_acc"/>
    <actuatorfrc name="table_dp" actuator="table"/>
    <accelerometer name="floor1_acc" site="floor1_acc"/>
    <accelerometer name="floor2_acc" site="floor2_acc"/>
    <actuatorfrc name="force_load_cell" actuator="force"/>
    <actuatorvel name="force_vel" actuator="force"/>
  </sensor>
</mujoco>
