"""The ``--validate`` options of ``mavplan plan`` and their defaults, light to import (the loop itself, with the
flight engine, is ``mavplan.sweep.until_safe``, imported only when ``--validate`` is given)."""

from __future__ import annotations

import argparse

from mavplan.sweep.draws import LEVELS

FLOOR_M = 0.5
"""Default least clearance every validation flight must keep to every real box (metres)."""
ROUNDS = 8
"""Default number of plan-and-fly rounds."""
TAIL_Z = 2.33
"""Default ``--tail-z``: once every flight keeps the floor, an obstacle some flight came within 5 m of the floor of
must also keep median − z·1.4826·MAD of the seeded flights' least clearances ≥ the floor (2.33: a robust normal
fit's 1-in-100 flight), or its margin grows; 0 turns this off (the least flown alone).  If growing for it fails, the last mission
every flight flew clear is kept (mavplan.sweep.until_safe, docs/sweep.md)."""
GROWTH_STEP_M = 0.1
"""A margin grows by the excursion below the floor rounded up to this step (at least one step)."""


def add_validate_arguments(p: argparse.ArgumentParser) -> None:
    """The ``--validate`` options of ``mavplan plan``."""
    g = p.add_argument_group("plan until flown-safe (--validate)")
    g.add_argument("--validate", action="store_true",
                   help="before writing anything, fly the mission calm and on --seeds draws; grow the margin of "
                   "any box a flight comes closer to than --clearance-floor-m and solve again; exit 8 if none passes")
    g.add_argument("--wind", type=float, default=5.0, metavar="M_S",
                   help="wind speed of the validation draws, from a direction drawn per seed (default 5)")
    g.add_argument("--turbulence", choices=list(LEVELS), default="moderate",
                   help="Dryden turbulence of the validation draws (default moderate)")
    g.add_argument("--seeds", type=int, default=20, metavar="N", help="validation draws besides the calm flight "
                   "(seeds 0..N-1; default 20)")
    g.add_argument("--clearance-floor-m", type=float, default=FLOOR_M, metavar="M",
                   help=f"least clearance every validation flight must keep to every real box (default {FLOOR_M:g})")
    g.add_argument("--tail-z", type=float, default=TAIL_Z, metavar="Z",
                   help=f"once every flight keeps the floor, also grow the margin of each obstacle a flight came "
                   f"within 5 m of the floor of until median - Z*1.4826*MAD of the seeded flights' clearances keeps it; "
                   f"keep the last all-clear mission if that fails (default {TAIL_Z:g}: a normal fit's 1-in-100 "
                   f"flight; 0: the least flown clearance alone)")
    g.add_argument("--validate-rounds", type=int, default=ROUNDS, metavar="N",
                   help=f"plan-and-fly rounds before giving up (default {ROUNDS})")
    g.add_argument("--workers", type=int, default=None, metavar="N",
                   help="local worker processes for the validation flights (default one per core)")
    g.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="fly the validation flights on an existing Dask cluster (tcp://HOST:8786), or 'serial'")
