"""JSBSim aircraft models flown by ``mavplan validate`` (installed as the package data ``mavplan.aircraft``)."""
