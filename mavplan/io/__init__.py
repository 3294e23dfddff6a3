"""Files in and out, one module per format: ``wpl`` (.waypoints), ``qgc_plan`` (.plan), ``geojson``,
``parm`` (.parm), with their shared item rules in ``item_rules``; ``mission_file`` chooses the format from
a file's suffix (``read_mission``, ``write_mission``).  plan.json is the trajectory's own form
(``mavplan.core.trajectory``).  Nothing is imported here, so importing one format costs only that one."""
