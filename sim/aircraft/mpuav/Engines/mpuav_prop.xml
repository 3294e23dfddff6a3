<?xml version="1.0"?>
<!--
  mpuav_prop: a 2-blade 13x10 in fixed-pitch propeller for mavplan's small UAV model (see sim/README.md).
  ixx: two 0.015 kg blades as thin rods of 0.165 m radius are (1/3) m r^2 each = 2.7e-4 kg m^2; with the
  motor's rotor ~3e-4.  The model uses 2.0e-3: JSBSim's trim marches the engine to its steady state in
  0.5 s steps, and below ~1.5e-3 that march diverges (trim fails at 10-12 m/s; measured).  The price is
  a slower thrust response (RPM time constant ~0.3-0.6 s), small beside TECS's 5 s time constant.  C_THRUST and C_POWER against the advance ratio J = V / (n D) have the
  shape of APC's published PER3 thin-electric data (e.g. JSBSim's engine/APC_18x8E.xml) stretched to a
  pitch/diameter ratio of ~0.77: zero thrust near J = 0.95, peak efficiency Ct J / Cp ~ 0.78 at J ~ 0.7.
  They are representative, not a measurement of one propeller.
-->
<propeller name="mpuav_prop">
  <ixx unit="KG*M2"> 2.0e-03 </ixx>
  <diameter unit="IN"> 13 </diameter>
  <numblades> 2 </numblades>
  <gearratio> 1.0 </gearratio>
  <constspeed> 0 </constspeed>
  <table name="C_THRUST" type="internal">
    <tableData>
      0.00   0.1100
      0.10   0.1080
      0.20   0.1040
      0.30   0.0970
      0.40   0.0880
      0.50   0.0760
      0.60   0.0620
      0.70   0.0460
      0.80   0.0280
      0.90   0.0080
      1.00  -0.0120
      1.20  -0.0500
    </tableData>
  </table>
  <table name="C_POWER" type="internal">
    <tableData>
      0.00   0.0650
      0.10   0.0650
      0.20   0.0640
      0.30   0.0620
      0.40   0.0590
      0.50   0.0550
      0.60   0.0490
      0.70   0.0410
      0.80   0.0310
      0.90   0.0180
      1.00   0.0040
      1.20  -0.0200
    </tableData>
  </table>
</propeller>
