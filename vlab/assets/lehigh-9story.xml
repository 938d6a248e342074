<mujoco model="lehigh-9story">
<!--
  lehigh-9story (seed 002): the Lehigh damped braced frame — three floors
  (joints 'floorN'), the frame's condensed stiffness and the DBF damping as
  fixed tendons along their eigenvectors, the bracings (joints 'braceN',
  tendons 'braceN_spring'), two MR dampers (stroke tendons 'damperN_stroke';
  their forces are applied by vlab's damper model) and three actuators
  'act1'..'act3' on the floors from the reaction wall.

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

  <option timestep="0.0001220703125"/>

  <worldbody>
    <geom size="8 4 0.1" type="plane" contype="0" conaffinity="0" rgba="0.85 0.85 0.85 1"/>
    <geom name="reaction_wall" size="0.5 1.5 5" pos="-4.5 0 5" type="box" contype="0" conaffinity="0" rgba="0.55 0.55 0.5 1"/>
    <geom size="0.3 0.4 0.05" pos="-2.285 0 0.05" type="box" contype="0" conaffinity="0" rgba="0.3 0.3 0.3 1"/>
    <geom size="0.3 0.4 0.05" pos="2.285 0 0.05" type="box" contype="0" conaffinity="0" rgba="0.3 0.3 0.3 1"/>
    <body name="floor1" pos="0 0 2.7933333333333334">
      <joint name="floor1" type="slide" axis="1 0 0"/>
      <geom name="beam1" size="2.435 0.15 0.13" type="box" contype="0" conaffinity="0" rgba="0.25 0.4 0.65 1" mass="3150"/>
      <geom size="0.1 0.1 1.3966666666666667" pos="-2.285 0 -1.3966666666666667" type="box" contype="0" conaffinity="0" rgba="0.2 0.3 0.5 1" mass="0"/>
      <geom size="0.1 0.1 1.3966666666666667" pos="2.285 0 -1.3966666666666667" type="box" contype="0" conaffinity="0" rgba="0.2 0.3 0.5 1" mass="0"/>
      <geom size="0.18 0.7825" pos="-3.2175000000000002 0 0" quat="0.707107 0 -0.707107 0" type="cylinder" contype="0" conaffinity="0" rgba="0.7 0.7 0.75 1" mass="0"/>
      <site name="floor1_acc"/>
    </body>
    <body name="floor2" pos="0 0 5.586666666666667">
      <joint name="floor2" type="slide" axis="1 0 0"/>
      <geom name="beam2" size="2.435 0.15 0.13" type="box" contype="0" conaffinity="0" rgba="0.25 0.4 0.65 1" mass="3150"/>
      <geom size="0.1 0.1 1.3966666666666667" pos="-2.285 0 -1.3966666666666667" type="box" contype="0" conaffinity="0" rgba="0.2 0.3 0.5 1" mass="0"/>
      <geom size="0.1 0.1 1.3966666666666667" pos="2.285 0 -1.3966666666666667" type="box" contype="0" conaffinity="0" rgba="0.2 0.3 0.5 1" mass="0"/>
      <geom size="0.18 0.7825" pos="-3.2175000000000002 0 0" quat="0.707107 0 -0.707107 0" type="cylinder" contype="0" conaffinity="0" rgba="0.7 0.7 0.75 1" mass="0"/>
      <site name="floor2_acc"/>
    </body>
    <body name="floor3" pos="0 0 8.38">
      <joint name="floor3" type="slide" axis="1 0 0"/>
      <geom name="beam3" size="2.435 0.15 0.13" type="box" contype="0" conaffinity="0" rgba="0.25 0.4 0.65 1" mass="3150"/>
      <geom size="0.1 0.1 1.3966666666666667" pos="-2.285 0 -1.3966666666666667" type="box" contype="0" conaffinity="0" rgba="0.2 0.3 0.5 1" mass="0"/>
      <geom size="0.1 0.1 1.3966666666666667" pos="2.285 0 -1.3966666666666667" type="box" contype="0" conaffinity="0" rgba="0.2 0.3 0.5 1" mass="0"/>
      <geom size="0.18 0.7825" pos="-3.2175000000000002 0 0" quat="0.707107 0 -0.707107 0" type="cylinder" contype="0" conaffinity="0" rgba="0.7 0.7 0.75 1" mass="0"/>
      <site name="floor3_acc"/>
    </body>
    <body name="brace1" pos="0 0 0.45">
      <joint name="brace1" type="slide" axis="1 0 0"/>
      <geom size="0.25 0.2 0.12" type="box" contype="0" conaffinity="0" rgba="0.8 0.5 0.2 1" mass="300"/>
      <geom size="0.06 1.5203675085686064" pos="-1.0425 0 1.1066666666666667" quat="0.36885350495742397 0 0.9294875426172335 0" type="capsule" contype="0" conaffinity="0" rgba="0.6 0.6 0.2 1" mass="0"/>
      <geom size="0.06 1.5203675085686064" pos="1.0425 0 1.1066666666666667" quat="0.36885350495742397 0 -0.9294875426172335 0" type="capsule" contype="0" conaffinity="0" rgba="0.6 0.6 0.2 1" mass="0"/>
      <geom name="damper1" size="0.12 0.675" pos="-0.925 0 0" quat="0.707107 0 -0.707107 0" type="cylinder" contype="0" conaffinity="0" rgba="0.75 0.2 0.2 1" mass="0"/>
    </body>
    <body name="brace2" pos="0 0 3.2433333333333336">
      <joint name="brace2" type="slide" axis="1 0 0"/>
      <geom size="0.25 0.2 0.12" type="box" contype="0" conaffinity="0" rgba="0.8 0.5 0.2 1" mass="300"/>
      <geom size="0.06 1.5203675085686064" pos="-1.0425 0 1.1066666666666667" quat="0.36885350495742397 0 0.9294875426172335 0" type="capsule" contype="0" conaffinity="0" rgba="0.6 0.6 0.2 1" mass="0"/>
      <geom size="0.06 1.5203675085686064" pos="1.0425 0 1.1066666666666667" quat="0.36885350495742397 0 -0.9294875426172335 0" type="capsule" contype="0" conaffinity="0" rgba="0.6 0.6 0.2 1" mass="0"/>
      <geom name="damper2" size="0.12 0.675" pos="-0.925 0 0" quat="0.707107 0 -0.707107 0" type="cylinder" contype="0" conaffinity="0" rgba="0.75 0.2 0.2 1" mass="0"/>
    </body>
  </worldbody>

  <tendon>
    <fixed name="frame_k1" stiffness="2657949.937167752" springlength="0">
      <joint joint="floor1" coef="0.15935482156139907"/>
      <joint joint="floor2" coef="0.45015579282102575"/>
      <joint joint="floor3" coef="0.8786158449714008"/>
    </fixed>
    <fixed name="frame_k2" stiffness="23020467.05957483" springlength="0">
      <joint joint="floor1" coef="0.6980787662637631"/>
      <joint joint="floor2" coef="0.577928864724726"/>
      <joint joint="floor3" coef="-0.4227106142618758"/>
    </fixed>
    <fixed name="frame_k3" stiffness="102021583.00325744" springlength="0">
      <joint joint="floor1" coef="-0.6980630895103946"/>
      <joint joint="floor2" coef="0.6807040395852397"/>
      <joint joint="floor3" coef="-0.2221484493655971"/>
    </fixed>
    <fixed name="brace1_spring" stiffness="48600000" springlength="0">
      <joint joint="floor1" coef="1"/>
      <joint joint="brace1" coef="-1"/>
    </fixed>
    <fixed name="damper1_stroke" springlength="0">
      <joint joint="brace1" coef="1"/>
    </fixed>
    <fixed name="brace2_spring" stiffness="42135000" springlength="0">
      <joint joint="floor2" coef="1"/>
      <joint joint="brace2" coef="-1"/>
    </fixed>
    <fixed name="damper2_stroke" springlength="0">
      <joint joint="brace2" coef="1"/>
      <joint joint="floor1" coef="-1"/>
    </fixed>
    <fixed name="dbf_c1" damping="5909.024037940882" springlength="0">
      <joint joint="floor1" coef="-0.17950956546623045"/>
      <joint joint="floor2" coef="-0.36495069047172674"/>
      <joint joint="floor3" coef="-0.4703284138593891"/>
      <joint joint="brace1" coef="-0.32588714450975925"/>
      <joint joint="brace2" coef="-0.7121629459541694"/>
    </fixed>
    <fixed name="dbf_c2" damping="9818.488395394845" springlength="0">
      <joint joint="floor1" coef="-0.19919999056052717"/>
      <joint joint="floor2" coef="0.042167762625278105"/>
      <joint joint="floor3" coef="0.23528796966915294"/>
      <joint joint="brace1" coef="-0.9057668297508602"/>
      <joint joint="brace2" coef="0.28769300479488313"/>
    </fixed>
    <fixed name="dbf_c3" damping="13598.394209183632" springlength="0">
      <joint joint="floor1" coef="0.0055309776102739246"/>
      <joint joint="floor2" coef="-0.12124360158130737"/>
      <joint joint="floor3" coef="-0.793600402476974"/>
      <joint joint="brace1" coef="-0.023791775086210012"/>
      <joint joint="brace2" coef="0.5957363091073934"/>
    </fixed>
    <fixed name="dbf_c4" damping="37471.45185817523" springlength="0">
      <joint joint="floor1" coef="0.6481096650307412"/>
      <joint joint="floor2" coef="0.6414583937575349"/>
      <joint joint="floor3" coef="-0.24811559429086935"/>
      <joint joint="brace1" coef="-0.2456681926787404"/>
      <joint joint="brace2" coef="-0.21580264629377038"/>
    </fixed>
    <fixed name="dbf_c5" damping="64143.798784927225" springlength="0">
      <joint joint="floor1" coef="-0.7127544809029451"/>
      <joint joint="floor2" coef="0.6624681060043457"/>
      <joint joint="floor3" coef="-0.17907486563879463"/>
      <joint joint="brace1" coef="0.11164725572337268"/>
      <joint joint="brace2" coef="-0.09265064093505435"/>
    </fixed>
  </tendon>

  <actuator>
    <general name="act1" joint="floor1" ctrllimited="false" dyntype="integrator" biastype="affine" gainprm="530750769.2307692" biasprm="0 -530750769.2307692"/>
    <general name="act2" joint="floor2" ctrllimited="false" dyntype="integrator" biastype="affine" gainprm="530750769.2307692" biasprm="0 -530750769.2307692"/>
    <general name="act3" joint="floor3" ctrllimited="false" dyntype="integrator" biastype="affine" gainprm="530750769.2307692" biasprm="0 -530750769.2307692"/>
  </actuator>

  <sensor>
    <jointpos joint="floor1" name="floor1_lvdt"/>
    <accelerometer site="floor1_acc" name="floor1_acc"/>
    <jointpos joint="floor2" name="floor2_lvdt"/>
    <accelerometer site="floor2_acc" name="floor2_acc"/>
    <jointpos joint="floor3" name="floor3_lvdt"/>
    <accelerometer site="floor3_acc" name="floor3_acc"/>

    <tendonpos tendon="damper1_stroke" name="damper1_lvdt"/>

    <tendonpos tendon="damper2_stroke" name="damper2_lvdt"/>

    <actuatorfrc actuator="act1" name="act1_force"/>

    <actuatorfrc actuator="act2" name="act2_force"/>

    <actuatorfrc actuator="act3" name="act3_force"/>
  </sensor>
</mujoco>
