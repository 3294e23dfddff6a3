"""mavplan: MILP trajectories for fixed-wing UAVs, as MAVLink missions, validated in JSBSim.

Flow: ``Scenario → milp/solve → Trajectory → Mission → formats | link → flight → validate``.
Importing the package imports nothing heavy; each stage lives in its own module.
"""

__version__ = "0.1.0"
