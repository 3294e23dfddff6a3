<?xml version="1.0"?>
<!--
  mpuav_motor: the electric motor of mavplan's small UAV model (see sim/README.md).
  JSBSim's FGElectric delivers power = throttle x rated power at any RPM; the propeller's inertia
  (mpuav_prop.xml) keeps the RPM from collapsing, which is why throttle must never drive a stopped
  propeller (torque = power / RPM: NaN within 0.05 s).
-->
<electric_engine name="mpuav_motor">
  <power unit="WATTS"> 600.0 </power>
</electric_engine>
