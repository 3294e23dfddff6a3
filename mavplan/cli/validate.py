"""``mavplan validate``: fly the mission in JSBSim and judge the flown track.

PLACEHOLDER: the Validate issue (#5) implements this module.
"""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    pass
