"""Trajectory → MAVLink mission, one job per module (docs/mission.md): ``items`` (the MAVLink data), ``home``
(the home-row rule), ``options`` (``MissionOptions``), ``waypoints`` (which samples become waypoints),
``turns``, ``legs`` (the exact leg tests), ``manoeuvres`` (lead-in, loiter, landing), ``params`` (the .parm
values), ``flyability`` (can TECS and the bank limit fly the plan's turns), ``fences``, ``enu`` (where the items
are), ``saved`` (a plan.json read back), ``build`` (the assembly: ``plan_mission``, ``build_mission``).  Nothing
is imported here, so ``mission.items`` stays light."""
