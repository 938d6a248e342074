<mujoco model="frame-on-table">
<!--
  A three-storey frame on a uniaxial shake table (vlab lab kind "shake-table").

  What vlab reads from this file (see frame_on_table.toml and docs/LAB_GUIDE_shake_table.md):
  * the table: body 'table' on the slide joint 'table' (its damping is the rollers'
    viscous friction, N.s/m); the platform's mass is the geoms' (kg);
  * its oil column: actuator 'table', an integrator (ctrl = piston rate, m/s, set by
    vlab's servo-valve model) with gainprm = k_h and biasprm = "0 -k_h":
    k_h = 4 beta A^2 / V = 1.1e8 N/m (A = 7.0e-3 m2, beta = 1.4 GPa, V = 2.5 l);
    with the 1750 kg that moves (platform 800 + base plate 50 + frame 900) the
    oil-column mode is sqrt(k_h/m)/2pi = 40 Hz, well above the frame's 3.2/8.9/12.8 Hz;
  * the specimen: storeys on chained slide joints 'storey1..3' (each relative to the
    floor below, the first to the table); a joint's stiffness (N/m) and damping (N.s/m)
    are the storey's, a floor's mass the slab's (kg). Storey: 6e5 N/m, 1200 N.s/m
    (stiffness-proportional: 2 % in the first mode); floors 300 kg;
  * the sensors: table LVDT, table accelerometer, the oil column's force (differential
    pressure x area), the load cell under the frame, one accelerometer per floor.

  Opens in MuJoCo's viewer as it is: python -m mujoco.viewer --mjcf frame_on_table.xml
  Units SI. Edit a stiffness or a mass here and both the physical half and the reference
  simulation change.
-->
  <option timestep="0.0002" integrator="implicitfast"/>

  <worldbody>
    <geom type="plane" size="3 3 0.1" contype="0" conaffinity="0" rgba="0.85 0.85 0.85 1"/>
    <body name="table" pos="0 0 0.1">
      <joint name="table" type="slide" axis="1 0 0" damping="2000"/>
      <geom name="platform" type="box" size="0.75 0.75 0.05" mass="800" contype="0" conaffinity="0" rgba="0.3 0.35 0.45 1"/>
      <site name="table_acc" pos="0 0 0.05"/>
      <!-- the base plate, bolted to the platform through the load cell -->
      <body name="base" pos="0 0 0.05">
        <geom name="base_plate" type="box" size="0.45 0.45 0.01" pos="0 0 0.01" mass="50" contype="0" conaffinity="0" rgba="0.5 0.5 0.52 1"/>
        <site name="load_cell"/>
        <body name="floor1" pos="0 0 0.8">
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
            <site name="floor2_acc"/>
            <body name="floor3" pos="0 0 0.8">
              <joint name="storey3" type="slide" axis="1 0 0" stiffness="600000" damping="1200"/>
              <geom name="slab3" type="box" size="0.4 0.4 0.03" mass="300" contype="0" conaffinity="0" rgba="0.75 0.55 0.3 1"/>
              <geom type="box" size="0.015 0.015 0.38" pos="-0.37 -0.37 -0.4" mass="0" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1"/>
              <geom type="box" size="0.015 0.015 0.38" pos="0.37 -0.37 -0.4" mass="0" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1"/>
              <geom type="box" size="0.015 0.015 0.38" pos="-0.37 0.37 -0.4" mass="0" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1"/>
              <geom type="box" size="0.015 0.015 0.38" pos="0.37 0.37 -0.4" mass="0" contype="0" conaffinity="0" rgba="0.2 0.2 0.2 1"/>
              <site name="floor3_acc"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="table" joint="table" ctrllimited="false" dyntype="integrator" gainprm="1.1e8" biastype="affine" biasprm="0 -1.1e8"/>
  </actuator>

  <sensor>
    <jointpos name="table_lvdt" joint="table"/>
    <accelerometer name="table_acc" site="table_acc"/>
    <actuatorfrc name="table_dp" actuator="table"/>
    <force name="load_cell" site="load_cell"/>
    <accelerometer name="floor1_acc" site="floor1_acc"/>
    <accelerometer name="floor2_acc" site="floor2_acc"/>
    <accelerometer name="floor3_acc" site="floor3_acc"/>
  </sensor>
</mujoco>
