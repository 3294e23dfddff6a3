<?xml version="1.0"?>
<!--
  mpuav: mavplan's small electric fixed-wing UAV (3 kg, 2 m span, 0.5 m^2 wing), documented in sim/README.md.

  Non-dimensional coefficients: the Aerosonde set of Beard & McLain, "Small Unmanned Aircraft: Theory and
  Practice", Princeton University Press, 2012, Appendix E (Table E.2), unchanged except
    * parasitic drag CDp 0.025 (the Zagi set of the same appendix; the Aerosonde's 0.0437 is for a
      fuselage with a piston engine),
    * aileron yaw Cn_da -0.01 (small adverse yaw, as measured on most small UAVs, instead of 0.06).
  Lift is linear (CL0 + CLa alpha) up to alpha = 15 deg (CL_max 1.18) and falls off beyond: stall speed
  ~9 m/s at 3 kg.  Drag is CDp + CL^2 / (pi e AR) with e = 0.9, AR = 8, plus a flat-plate rise past stall.
  Geometry and mass are this model's own: S = 0.5 m^2, b = 2.0 m, c = 0.25 m, m = 3.0 kg; inertias are
  the Aerosonde's scaled by mass and by span^2 (Ixx, Izz) or chord*length (Iyy).
  Body axes: x forward, y right, z down; JSBSim's structural frame has x aft.  All reference points coincide.
-->
<fdm_config name="mpuav" version="2.0" release="BETA"
            xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
            xsi:noNamespaceSchemaLocation="http://jsbsim.sourceforge.net/JSBSim.xsd">
  <fileheader>
    <author>mavplan</author>
    <description>Small electric fixed-wing UAV, 3 kg, 2 m span; coefficients from Beard and McLain (2012)</description>
    <reference refID="BeardMcLain2012" author="R. W. Beard, T. W. McLain"
               title="Small Unmanned Aircraft: Theory and Practice, Appendix E" date="2012"/>
  </fileheader>

  <metrics>
    <wingarea unit="M2"> 0.50 </wingarea>
    <wingspan unit="M"> 2.00 </wingspan>
    <chord unit="M"> 0.25 </chord>
    <htailarea unit="M2"> 0.07 </htailarea>
    <htailarm unit="M"> 0.80 </htailarm>
    <vtailarea unit="M2"> 0.04 </vtailarea>
    <vtailarm unit="M"> 0.80 </vtailarm>
    <location name="AERORP" unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
    <location name="EYEPOINT" unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
    <location name="VRP" unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
  </metrics>

  <mass_balance>
    <!-- Aerosonde (13.5 kg, b 2.9 m): Jx 0.8244, Jy 1.135, Jz 1.759, Jxz 0.1204 kg m^2, scaled to 3 kg, b 2 m -->
    <ixx unit="KG*M2"> 0.087 </ixx>
    <iyy unit="KG*M2"> 0.120 </iyy>
    <izz unit="KG*M2"> 0.186 </izz>
    <ixz unit="KG*M2"> 0.0127 </ixz>
    <emptywt unit="KG"> 3.0 </emptywt>
    <location name="CG" unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
  </mass_balance>

  <ground_reactions>
    <!-- JSBSim requires this element.  The aircraft is only ever simulated airborne, so one contact with a
         negligible spring: touching the ground is judged from the flown track (mavplan.validate), never
         softened by landing gear. -->
    <contact type="STRUCTURE" name="BELLY">
      <location unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> -0.05 </z> </location>
      <static_friction> 0.0 </static_friction>
      <dynamic_friction> 0.0 </dynamic_friction>
      <spring_coeff unit="LBS/FT"> 0.1 </spring_coeff>
      <damping_coeff unit="LBS/FT/SEC"> 0.01 </damping_coeff>
    </contact>
  </ground_reactions>

  <propulsion>
    <engine file="mpuav_motor">
      <feed>0</feed>
      <thruster file="mpuav_prop">
        <location unit="M"> <x> -0.40 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
        <orient unit="DEG"> <roll> 0 </roll> <pitch> 0 </pitch> <yaw> 0 </yaw> </orient>
        <sense> 1 </sense>
        <p_factor> 0.0 </p_factor>
      </thruster>
    </engine>
    <!-- FGElectric needs no fuel, but JSBSim's engines are fed from a tank: a token battery-weight tank. -->
    <tank type="FUEL">
      <location unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
      <capacity unit="LBS"> 0.001 </capacity>
      <contents unit="LBS"> 0.001 </contents>
    </tank>
  </propulsion>

  <flight_control name="mpuav">
    <!-- Commands are normalised to [-1, 1]; servos are first-order lags of 1/30 s and deflect +-25 deg.
         Signs (Beard and McLain): +elevator = trailing edge down = nose down; +aileron = roll right;
         +rudder = nose left (Cn_dr < 0). -->
    <channel name="pitch">
      <summer name="fcs/elevator-sum">
        <input>fcs/elevator-cmd-norm</input>
        <input>fcs/pitch-trim-cmd-norm</input>
        <clipto> <min>-1</min> <max>1</max> </clipto>
      </summer>
      <actuator name="fcs/elevator-servo">
        <input>fcs/elevator-sum</input>
        <clipto> <min>-1</min> <max>1</max> </clipto>
      </actuator>
      <aerosurface_scale name="fcs/elevator-control">
        <input>fcs/elevator-servo</input>
        <range> <min>-0.436</min> <max>0.436</max> </range>
        <output>fcs/elevator-pos-rad</output>
      </aerosurface_scale>
    </channel>
    <channel name="roll">
      <summer name="fcs/aileron-sum">
        <input>fcs/aileron-cmd-norm</input>
        <input>fcs/roll-trim-cmd-norm</input>
        <clipto> <min>-1</min> <max>1</max> </clipto>
      </summer>
      <actuator name="fcs/aileron-servo">
        <input>fcs/aileron-sum</input>
        <clipto> <min>-1</min> <max>1</max> </clipto>
      </actuator>
      <aerosurface_scale name="fcs/aileron-control">
        <input>fcs/aileron-servo</input>
        <range> <min>-0.436</min> <max>0.436</max> </range>
        <output>fcs/left-aileron-pos-rad</output>
      </aerosurface_scale>
    </channel>
    <channel name="yaw">
      <summer name="fcs/rudder-sum">
        <input>fcs/rudder-cmd-norm</input>
        <input>fcs/yaw-trim-cmd-norm</input>
        <clipto> <min>-1</min> <max>1</max> </clipto>
      </summer>
      <actuator name="fcs/rudder-servo">
        <input>fcs/rudder-sum</input>
        <clipto> <min>-1</min> <max>1</max> </clipto>
      </actuator>
      <aerosurface_scale name="fcs/rudder-control">
        <input>fcs/rudder-servo</input>
        <range> <min>-0.436</min> <max>0.436</max> </range>
        <output>fcs/rudder-pos-rad</output>
      </aerosurface_scale>
    </channel>
  </flight_control>

  <aerodynamics>
    <axis name="LIFT">
      <function name="aero/force/lift_alpha">
        <description>Lift: CL0 + CLa alpha (CL0 0.28, CLa 3.45 /rad), stall past 15 deg</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <table>
            <independentVar lookup="row">aero/alpha-rad</independentVar>
            <tableData>
              -1.57  0.000
              -0.60 -0.700
              -0.40 -0.800
              -0.30 -0.755
              -0.20 -0.410
              -0.10 -0.065
               0.00  0.280
               0.10  0.625
               0.20  0.970
               0.26  1.177
               0.30  1.100
               0.40  0.950
               0.60  0.900
               0.80  0.800
               1.57  0.000
            </tableData>
          </table>
        </product>
      </function>
      <function name="aero/force/lift_q">
        <description>Lift due to pitch rate: CLq 0 for the Aerosonde; the tail gives some: 2.0 (Zagi 2.8932)</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>aero/ci2vel</property>
          <property>velocities/q-aero-rad_sec</property>
          <value>2.0</value>
        </product>
      </function>
      <function name="aero/force/lift_de">
        <description>Lift due to elevator: CL_de -0.36 /rad</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>fcs/elevator-pos-rad</property>
          <value>-0.36</value>
        </product>
      </function>
    </axis>

    <axis name="DRAG">
      <function name="aero/force/drag_alpha">
        <description>Drag: CDp 0.025 + CL^2/(pi 0.9 8), flat-plate rise past stall</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <table>
            <independentVar lookup="row">aero/alpha-rad</independentVar>
            <tableData>
              -1.57  1.300
              -0.60  0.550
              -0.40  0.200
              -0.30  0.050
              -0.20  0.0324
              -0.10  0.0252
               0.00  0.0285
               0.10  0.0423
               0.20  0.0666
               0.26  0.0862
               0.30  0.130
               0.40  0.250
               0.60  0.550
               0.80  0.850
               1.57  1.300
            </tableData>
          </table>
        </product>
      </function>
      <function name="aero/force/drag_beta">
        <description>Drag due to sideslip: 0.2 beta^2</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>aero/beta-rad</property>
          <property>aero/beta-rad</property>
          <value>0.2</value>
        </product>
      </function>
    </axis>

    <axis name="SIDE">
      <function name="aero/force/side_beta">
        <description>Side force due to sideslip: CY_beta -0.98 /rad</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>aero/beta-rad</property>
          <value>-0.98</value>
        </product>
      </function>
      <function name="aero/force/side_dr">
        <description>Side force due to rudder: CY_dr -0.17 /rad</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>fcs/rudder-pos-rad</property>
          <value>-0.17</value>
        </product>
      </function>
    </axis>

    <axis name="ROLL">
      <function name="aero/moment/roll_beta">
        <description>Cl_beta -0.12 /rad</description>
        <product>
          <property>aero/qbar-psf</property> <property>metrics/Sw-sqft</property> <property>metrics/bw-ft</property>
          <property>aero/beta-rad</property> <value>-0.12</value>
        </product>
      </function>
      <function name="aero/moment/roll_p">
        <description>Cl_p -0.26</description>
        <product>
          <property>aero/qbar-psf</property> <property>metrics/Sw-sqft</property> <property>metrics/bw-ft</property>
          <property>aero/bi2vel</property> <property>velocities/p-aero-rad_sec</property> <value>-0.26</value>
        </product>
      </function>
      <function name="aero/moment/roll_r">
        <description>Cl_r 0.14</description>
        <product>
          <property>aero/qbar-psf</property> <property>metrics/Sw-sqft</property> <property>metrics/bw-ft</property>
          <property>aero/bi2vel</property> <property>velocities/r-aero-rad_sec</property> <value>0.14</value>
        </product>
      </function>
      <function name="aero/moment/roll_da">
        <description>Cl_da 0.08 /rad</description>
        <product>
          <property>aero/qbar-psf</property> <property>metrics/Sw-sqft</property> <property>metrics/bw-ft</property>
          <property>fcs/left-aileron-pos-rad</property> <value>0.08</value>
        </product>
      </function>
      <function name="aero/moment/roll_dr">
        <description>Cl_dr 0.105 /rad</description>
        <product>
          <property>aero/qbar-psf</property> <property>metrics/Sw-sqft</property> <property>metrics/bw-ft</property>
          <property>fcs/rudder-pos-rad</property> <value>0.105</value>
        </product>
      </function>
    </axis>

    <axis name="PITCH">
      <function name="aero/moment/pitch_0">
        <description>Cm0 -0.02338</description>
        <product>
          <property>aero/qbar-psf</property> <property>metrics/Sw-sqft</property> <property>metrics/cbarw-ft</property>
          <value>-0.02338</value>
        </product>
      </function>
      <function name="aero/moment/pitch_alpha">
        <description>Cm_alpha -0.38 /rad</description>
        <product>
          <property>aero/qbar-psf</property> <property>metrics/Sw-sqft</property> <property>metrics/cbarw-ft</property>
          <property>aero/alpha-rad</property> <value>-0.38</value>
        </product>
      </function>
      <function name="aero/moment/pitch_q">
        <description>Cm_q -3.6</description>
        <product>
          <property>aero/qbar-psf</property> <property>metrics/Sw-sqft</property> <property>metrics/cbarw-ft</property>
          <property>aero/ci2vel</property> <property>velocities/q-aero-rad_sec</property> <value>-3.6</value>
        </product>
      </function>
      <function name="aero/moment/pitch_de">
        <description>Cm_de -0.5 /rad</description>
        <product>
          <property>aero/qbar-psf</property> <property>metrics/Sw-sqft</property> <property>metrics/cbarw-ft</property>
          <property>fcs/elevator-pos-rad</property> <value>-0.5</value>
        </product>
      </function>
    </axis>

    <axis name="YAW">
      <function name="aero/moment/yaw_beta">
        <description>Cn_beta 0.25 /rad</description>
        <product>
          <property>aero/qbar-psf</property> <property>metrics/Sw-sqft</property> <property>metrics/bw-ft</property>
          <property>aero/beta-rad</property> <value>0.25</value>
        </product>
      </function>
      <function name="aero/moment/yaw_p">
        <description>Cn_p 0.022</description>
        <product>
          <property>aero/qbar-psf</property> <property>metrics/Sw-sqft</property> <property>metrics/bw-ft</property>
          <property>aero/bi2vel</property> <property>velocities/p-aero-rad_sec</property> <value>0.022</value>
        </product>
      </function>
      <function name="aero/moment/yaw_r">
        <description>Cn_r -0.35</description>
        <product>
          <property>aero/qbar-psf</property> <property>metrics/Sw-sqft</property> <property>metrics/bw-ft</property>
          <property>aero/bi2vel</property> <property>velocities/r-aero-rad_sec</property> <value>-0.35</value>
        </product>
      </function>
      <function name="aero/moment/yaw_da">
        <description>Cn_da -0.01 /rad (adverse yaw)</description>
        <product>
          <property>aero/qbar-psf</property> <property>metrics/Sw-sqft</property> <property>metrics/bw-ft</property>
          <property>fcs/left-aileron-pos-rad</property> <value>-0.01</value>
        </product>
      </function>
      <function name="aero/moment/yaw_dr">
        <description>Cn_dr -0.032 /rad</description>
        <product>
          <property>aero/qbar-psf</property> <property>metrics/Sw-sqft</property> <property>metrics/bw-ft</property>
          <property>fcs/rudder-pos-rad</property> <value>-0.032</value>
        </product>
      </function>
    </axis>
  </aerodynamics>
</fdm_config>
