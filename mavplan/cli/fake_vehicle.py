"""``mavplan fake-vehicle --listen URL``: run the ArduPilot-like fake vehicle the tests use, until Ctrl-C.

Something to upload to on a machine without an autopilot or SITL: it answers the mission protocol (upload,
download, clear, fence), the parameter protocol (PARAM_REQUEST_LIST with an ArduPlane 4.6 parameter set,
PARAM_REQUEST_READ, PARAM_SET) and TIMESYNC, with ArduPlane's timing (see
``mavplan.link.testing.fake_vehicle``).

URL is the connection string the *ground station* uses; the fake serves it from the other end, so the same
string goes to both (``udp:127.0.0.1:14550`` → the fake sends to 14550 where mavplan, MAVProxy or QGC
listen, as SITL does; ``tcp:HOST:PORT`` → the fake is a TCP server there, like SITL's 5760;
``udpout:HOST:PORT`` → the fake listens on HOST:PORT).
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from dataclasses import replace
from typing import Any

from mavplan.errors import InputError
from mavplan.link import load_signing_key
from mavplan.link.testing.fake_params import ARDUPLANE_PARAMS
from mavplan.link.testing.fake_vehicle import FakeVehicle, FakeVehicleConfig
from mavplan.link.transport import open_transport, parse_url

_MIRROR = {"udpin": "udpout", "udpout": "udpin", "tcp": "tcpin", "tcpin": "tcp"}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("fake-vehicle", help="run an ArduPilot-like fake vehicle to upload to (until Ctrl-C)",
                       description="Run mavplan's ArduPlane-like fake vehicle: mission, parameter and TIMESYNC "
                       "protocols, ArduPlane timing and parameter set. URL is the string the ground station "
                       "uses; the fake serves its other end.")
    p.add_argument("--listen", metavar="URL", required=True,
                   help="the ground station's connection string: udp:127.0.0.1:14550 (the fake sends there, "
                   "like SITL), tcp:HOST:PORT (the fake is the TCP server), udpout:HOST:PORT (the fake listens)")
    p.add_argument("--system-id", type=int, default=1, metavar="ID", help="the fake's MAVLink system id (default 1)")
    p.add_argument("--signing-key", default=None, metavar="KEY",
                   help="require MAVLink 2 signing with this key (a file or 64 hex digits; never printed)")
    p.add_argument("--quiet", action="store_true", help="no messages on stderr")
    p.set_defaults(func=run)


def fake_side(url: str) -> str:
    """The connection string the fake opens to serve a ground station using ``url``."""
    ep = parse_url(url)
    if ep.kind == "serial":
        return f"{ep.device}:{ep.baud}"
    return f"{_MIRROR[ep.kind]}:{ep.host}:{ep.port}"


def _stop_on_sigterm(_signum: int, _frame: Any) -> None:
    raise KeyboardInterrupt


def run(args: argparse.Namespace) -> int:
    if not 1 <= args.system_id <= 255:
        raise InputError(f"--system-id must be 1..255, got {args.system_id}")
    key = load_signing_key(args.signing_key) if args.signing_key else None
    side = fake_side(args.listen)
    say = (lambda _m: None) if args.quiet else (lambda m: print(f"mavplan: {m}", file=sys.stderr, flush=True))
    config = replace(FakeVehicleConfig(), system_id=args.system_id, signing_key=key, params=dict(ARDUPLANE_PARAMS))
    signal.signal(signal.SIGTERM, _stop_on_sigterm)
    signal.signal(signal.SIGINT, signal.default_int_handler)  # also when started with SIGINT ignored (`cmd &`)
    vehicle = FakeVehicle(open_transport(side), config, url=args.listen)
    uploads = 0
    try:
        vehicle.start()
        say(f"fake ArduPlane (system {args.system_id}, component 1{', signing required' if key else ''}) for a "
            f"ground station on {args.listen} ({side} here), {len(config.params)} parameters; Ctrl-C stops it")
        while True:
            time.sleep(0.2)
            if vehicle.uploads_completed != uploads:
                uploads = vehicle.uploads_completed
                say(f"upload {uploads} complete: the vehicle holds home + {len(vehicle.stored()) - 1} mission items"
                    f"{f' and {len(vehicle.fence)} fence items' if vehicle.fence else ''}")
    except KeyboardInterrupt:
        say("fake vehicle stopped")
    finally:
        vehicle.stop()
    return 0
