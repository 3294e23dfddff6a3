"""``mavplan upload`` / ``mavplan download``, and the --upload option of ``mavplan plan``.

PLACEHOLDER: the Upload issue (#4) implements this module.
Interface used by ``cli/plan.py``:
  add_upload_arguments(parser)        adds --upload URL (default None) and link options
  upload_from_args(args, mission)     uploads, verifies by read-back, raises LinkError/MissionMismatchError
"""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    pass


def add_upload_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--upload", metavar="URL", default=None)


def upload_from_args(args, mission) -> None:
    raise NotImplementedError
