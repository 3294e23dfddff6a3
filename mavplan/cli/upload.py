"""``mavplan upload FILE --to URL``, ``mavplan download --from URL --out F.waypoints``, ``mavplan clear``,
and the ``--upload URL`` option of ``mavplan plan``.

Interface used by ``cli/plan.py``:
  add_upload_arguments(parser)        adds --upload URL (default None) and the shared link options
  open_upload_link(args)              checks the options and the link (heartbeat) before a long solve
  upload_from_args(args, mission, link=None)
                                      uploads, verifies by read-back, raises LinkError/MissionMismatchError

Before an upload the vehicle's values of the mission's parameters (``--set-params FILE``, the mission's
own, or the ``.parm`` beside FILE) are read, one PARAM_REQUEST_READ each, and one warning line says which
differ: they are set after the upload with ``--set-params``, else the mission assumes them.

Exit 0 only when the read-back matches what was sent; 6 for link/protocol errors, 7 when the vehicle holds
something else (including a mixed old/new mission after a failed upload).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any, Callable

from mavplan.core.files import check_writable, write_atomic
from mavplan.errors import InputError
from mavplan.io.mission_file import read_mission
from mavplan.io.parm import read_params
from mavplan.io.wpl import write_waypoints
from mavplan.link import Timeouts, clear_mission, connect, download_mission, load_signing_key, upload_mission
from mavplan.link.params import check_params, differences, read_onboard
from mavplan.link.transport import parse_url


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("upload", help="upload a mission file to a vehicle and verify it by read-back",
                       description="Upload a .waypoints, .plan or saved plan.json mission (and its fence) over "
                       "MAVLink, read it back and compare item by item. Exit 0 only if the vehicle holds it.")
    p.add_argument("file", metavar="FILE", help="mission file: .waypoints, .plan, or a plan.json of `mavplan plan --json`")
    p.add_argument("--to", dest="url", metavar="URL", required=True, help=_URL_HELP)
    p.add_argument("--autopilot", choices=["ardupilot", "px4"], default=None,
                   help="how to read FILE (.waypoints: ardupilot by default; .plan: from the file)")
    p.add_argument("--quiet", action="store_true", help="no progress or summary on stderr")
    add_link_arguments(p)
    p.set_defaults(func=run_upload)

    p = sub.add_parser("download", help="read the mission held by a vehicle into a .waypoints file",
                       description="Download the vehicle's mission over MAVLink and write it as QGC WPL 110.")
    p.add_argument("--from", dest="url", metavar="URL", required=True, help=_URL_HELP)
    p.add_argument("--out", metavar="F.waypoints", required=True, help="output .waypoints file")
    p.add_argument("--force", action="store_true", help="overwrite an existing output file")
    p.add_argument("--quiet", action="store_true", help="no progress or summary on stderr")
    add_link_arguments(p, set_params=False)
    p.set_defaults(func=run_download)

    p = sub.add_parser("clear", help="clear the mission (and with --fence the fence) held by a vehicle",
                       description="Send MISSION_CLEAR_ALL and wait for the vehicle's acknowledgement.")
    p.add_argument("--to", dest="url", metavar="URL", required=True, help=_URL_HELP)
    p.add_argument("--fence", action="store_true", help="clear the fence too")
    p.add_argument("--quiet", action="store_true", help="no summary on stderr")
    add_link_arguments(p, set_params=False)
    p.set_defaults(func=run_clear)


_URL_HELP = ("a pymavlink connection string: udp:HOST:PORT (listen, e.g. udp:127.0.0.1:14550), udpout:HOST:PORT, "
             "tcp:HOST:PORT (SITL: tcp:127.0.0.1:5760), tcpin:HOST:PORT or a serial device /dev/ttyUSB0:57600")


def add_upload_arguments(p: argparse.ArgumentParser) -> None:
    """``--upload URL`` and the link options, for ``mavplan plan`` (which has its own --quiet)."""
    p.add_argument("--upload", metavar="URL", default=None, help="upload the mission and verify it: " + _URL_HELP)
    add_link_arguments(p)


def add_link_arguments(p: argparse.ArgumentParser, set_params: bool = True) -> None:
    g = p.add_argument_group("link")
    g.add_argument("--baud", type=int, default=None, metavar="N", help="serial baud if the URL has none (default 57600)")
    g.add_argument("--target-system", type=int, default=None, metavar="ID",
                   help="the autopilot's MAVLink system id (default: the first autopilot heard)")
    g.add_argument("--target-component", type=int, default=None, metavar="ID",
                   help="the autopilot's MAVLink component id (default: that of the first autopilot heartbeat "
                   "of the system, usually 1)")
    g.add_argument("--signing-key", default=None, metavar="KEY",
                   help="MAVLink 2 signing key: a file (64 hex digits or 32 bytes) or 64 hex digits; never printed. "
                   "The vehicle must first answer a signed TIMESYNC challenge, and only its answering stream counts")
    g.add_argument("--heartbeat-timeout-s", type=float, default=5.0, metavar="S",
                   help="how long to wait for the autopilot's heartbeat (default 5 s)")
    g.add_argument("--timeout-s", type=float, default=1.5, metavar="S",
                   help="protocol timeout before a resend (default 1.5 s, the MAVLink recommendation)")
    g.add_argument("--item-timeout-s", type=float, default=0.25, metavar="S",
                   help="per-item timeout before a resend (default 0.25 s)")
    g.add_argument("--retries", type=int, default=5, metavar="N",
                   help="resends after silence before a transfer fails (default 5)")
    if set_params:
        g.add_argument("--set-params", nargs="?", const="", default=None, metavar="FILE.parm",
                       help="also set the mission's ArduPilot parameters (its own, those of FILE.parm, or the "
                       ".parm beside the mission file) with PARAM_SET and read each back; without it they are "
                       "only compared with the vehicle's, and a warning names those that differ")


_TIMEOUT_MAX_S = 3600.0
_RETRIES_MAX = 1000


def _check_link_args(args: argparse.Namespace) -> None:
    if args.target_system is not None and not 1 <= args.target_system <= 255:
        raise InputError(f"--target-system must be 1..255, got {args.target_system}")
    if args.target_component is not None and not 1 <= args.target_component <= 255:
        raise InputError(f"--target-component must be 1..255, got {args.target_component}")
    if args.baud is not None and args.baud <= 0:
        raise InputError(f"--baud must be > 0, got {args.baud}")
    for name, value in (("heartbeat-timeout-s", args.heartbeat_timeout_s), ("timeout-s", args.timeout_s),
                        ("item-timeout-s", args.item_timeout_s)):  # inf or 1e300 would wait for ever
        if not 0 < value <= _TIMEOUT_MAX_S:
            raise InputError(f"--{name} must be within (0, {_TIMEOUT_MAX_S:g}] s, got {value}")
    if not 0 <= args.retries <= _RETRIES_MAX:
        raise InputError(f"--retries must be within 0..{_RETRIES_MAX}, got {args.retries}")


def _timeouts(args: argparse.Namespace) -> Any:
    return Timeouts(default_s=args.timeout_s, item_s=args.item_timeout_s, retries=args.retries)


def _say(args: argparse.Namespace) -> Callable[[str], None]:
    quiet = getattr(args, "quiet", False)
    return (lambda _m: None) if quiet else (lambda m: print(f"mavplan: {m}", file=sys.stderr))


class _ProgressBar:
    """One line per phase on stderr, redrawn per item; only on a terminal and without --quiet."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.phase = ""

    def __call__(self, phase: str, done: int, total: int) -> None:
        if not self.enabled or total <= 0:
            return
        if phase != self.phase and self.phase:
            sys.stderr.write("\n")
        self.phase = phase
        width = 30
        fill = int(width * done / total)
        sys.stderr.write(f"\r{phase:17s} [{'#' * fill}{'.' * (width - fill)}] {done}/{total}")
        sys.stderr.flush()

    def end(self) -> None:
        if self.enabled and self.phase:
            sys.stderr.write("\n")
            sys.stderr.flush()
            self.phase = ""


def _progress(args: argparse.Namespace) -> _ProgressBar:
    return _ProgressBar(not getattr(args, "quiet", False) and sys.stderr.isatty())


def _connect(args: argparse.Namespace, url: str) -> Any:
    key = load_signing_key(args.signing_key) if args.signing_key else None
    return connect(url, baud=args.baud, target_system=args.target_system, target_component=args.target_component,
                   signing_key=key, heartbeat_timeout_s=args.heartbeat_timeout_s)


def _mission_params(args: argparse.Namespace, mission: Any, file: str | None) -> tuple[Any, str]:
    """The parameters the mission assumes and where they come from: ``--set-params FILE``, the mission's
    own (``mavplan plan`` derives them), or the ``.parm`` beside FILE (same stem); checked here, before
    any link is opened."""
    if getattr(args, "set_params", None):
        params, source = read_params(args.set_params), args.set_params
    elif mission.params:
        params, source = tuple(mission.params), "the mission's parameters"
    elif file is not None and Path(file).with_suffix(".parm").is_file():
        sibling = Path(file).with_suffix(".parm")
        params, source = read_params(sibling), str(sibling)
        _say(args)(f"using {sibling}, the .parm beside {file}, as the settings the mission assumes")
    else:
        return mission, ""
    check_params(params, source)
    return replace(mission, params=params), source


def open_upload_link(args: argparse.Namespace) -> Any:
    """Check the link options and wait for the vehicle (heartbeat, signed session): what ``plan --upload``
    does before solving, so a wrong connection fails in seconds, not after the solve."""
    url = getattr(args, "upload", None) or args.url
    parse_url(url, args.baud)
    _check_link_args(args)
    _timeouts(args)
    if args.set_params:  # a missing or bad FILE.parm: exit 2 now, before the plan's files are written
        check_params(read_params(args.set_params), args.set_params)
    elif args.set_params == "" and getattr(args, "autopilot", None) == "px4":
        raise InputError("--set-params: a px4 mission carries no ArduPilot parameters; pass --set-params FILE.parm")
    return _connect(args, url)


def _compare_params(args: argparse.Namespace, link: Any, params: Any, source: str, from_file: bool) -> None:
    """One warning line when the vehicle's current values differ from the parameters the mission assumes."""
    say = _say(args)
    if not link.is_ardupilot:
        say(f"{source} not compared with the vehicle's: it is not ArduPilot")
        return
    onboard = read_onboard(link, tuple(n for n, _ in params), _timeouts(args))
    if all(v is None for v in onboard.values()):
        print(f"mavplan: warning: the vehicle answered none of the {len(onboard)} PARAM_REQUEST_READs for "
              f"{source}{link.silence_hint()}: whether it holds those settings is unknown", file=sys.stderr)
        return
    diffs = differences(onboard, params)
    if not diffs:
        say(f"the vehicle already holds the {len(params)} values of {source}")
        return
    if args.set_params is not None:
        then = "--set-params sets them after the upload"
    else:
        then = f"the mission assumes those settings: set them with --set-params{' ' + source if from_file else ''}"
    print(f"mavplan: warning: {len(diffs)} of the vehicle's parameters differ from {source}: {', '.join(diffs)}; "
          f"{then}", file=sys.stderr)


def upload_from_args(args: argparse.Namespace, mission: Any, link: Any = None, file: str | None = None) -> None:
    """Upload ``mission`` to ``args.upload`` (or ``args.url``), verify it, set parameters if asked.

    ``link``: one already opened by ``open_upload_link`` (closed here); ``file``: the mission file, whose
    sibling ``.parm`` is the settings the mission assumes when neither --set-params nor the mission has any.
    """
    try:
        url = getattr(args, "upload", None) or args.url
        _check_link_args(args)
        timeouts = _timeouts(args)
        say = _say(args)
        send_params = args.set_params is not None
        own = bool(mission.params)
        mission, source = _mission_params(args, mission, file)
        if send_params and not mission.params:
            raise InputError("--set-params: this mission carries no ArduPilot parameters; pass --set-params FILE.parm")
        if link is None:
            link = _connect(args, url)
    except BaseException:
        if link is not None:
            link.close()
        raise
    bar = _progress(args)
    try:
        say(f"{url}: autopilot system {link.target_system} component {link.target_component}"
            f"{' (ArduPilot)' if link.is_ardupilot else ''}{', signed session proved' if link.session else ''}")
        if mission.params:
            _compare_params(args, link, mission.params, source, from_file=not own and not args.set_params)
        try:
            report = upload_mission(link, mission, timeouts, send_params=send_params, progress=bar,
                                    log=lambda m: (bar.end(), say(m)))
        finally:
            bar.end()
    finally:
        link.close()
    for note in report.notes:
        say(note)
    if link.foreign_count:
        say(f"ignored {link.foreign_count} messages from other systems or components")
    parts = ", ".join(f"{n} {k} items" for k, n in report.verified.items())
    extra = f", {len(report.params)} parameters set and read back" if report.params else ""
    say(f"verified by read-back: {parts}{extra} ({report.duration_s:.2f} s, {report.resends} resends)")


def run_upload(args: argparse.Namespace) -> int:
    parse_url(args.url, args.baud)
    _check_link_args(args)
    mission = read_mission(args.file, args.autopilot)
    if not mission.items:
        raise InputError(f"{args.file}: the mission has no items (use `mavplan clear` to empty the vehicle)")
    upload_from_args(args, mission, file=args.file)
    return 0


def run_download(args: argparse.Namespace) -> int:
    parse_url(args.url, args.baud)
    _check_link_args(args)
    check_writable(args.out, args.force)
    say = _say(args)
    link = _connect(args, args.url)
    bar = _progress(args)
    try:
        mission = download_mission(link, _timeouts(args), fence=False, progress=bar,
                                   log=lambda m: (bar.end(), say(m)))
    finally:
        bar.end()
        link.close()
    if not mission.items:
        raise InputError(f"{args.url}: the vehicle holds no mission items; nothing written to {args.out}")
    write_atomic(args.out, write_waypoints(mission), force=args.force)
    say(f"{args.out}: {len(mission.items)} items from system {link.target_system}")
    return 0


def run_clear(args: argparse.Namespace) -> int:
    parse_url(args.url, args.baud)
    _check_link_args(args)
    link = _connect(args, args.url)
    try:
        clear_mission(link, _timeouts(args), fence=args.fence)
    finally:
        link.close()
    _say(args)(f"cleared the mission{' and fence' if args.fence else ''} of system {link.target_system}")
    return 0
