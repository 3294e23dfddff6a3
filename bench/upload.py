"""Upload benchmark: a 200-item mission over loopback UDP (and TCP), clean and through the seeded fault proxy.

    .venv/bin/python bench/upload.py                 # all figures (several minutes, runs in parallel)
    .venv/bin/python bench/upload.py --runs 10       # fewer lossy runs

Prints:
1. clean loopback upload + read-back verify time (median of 7; goal <= 1 s), against the fake ArduPilot
   (over UDP and over TCP, both ends pymavlink mavutil links) and against MAVSDK's MissionRawServer;
2. 100 seeded runs at 30 % loss each way (+5 % duplicates, +5 % reordering) against a fast re-requesting
   vehicle: verified runs (goal 100/100), corrupted runs (reported verified but the vehicle holds something
   else; goal 0), median time;
3. 100 runs at 10 % loss with ArduPilot's rules (1 s re-request, 8 s cancel, an item outside a transfer answered
   MAV_MISSION_ERROR, AP_Mission storage; goal 100/100 verified, 0 false successes);
4. runs at 30 % loss with ArduPilot timing: false successes (goal 0) — failures are expected and honest.

"Corrupted" is judged against the fake vehicle's own storage, not against mavplan's report.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor

N_ITEMS = 200


def _truth_ok(vehicle, mission) -> bool:
    from mavplan.link.verify import ardupilot_expected, compare_items

    return compare_items(tuple(mission.items), vehicle.stored(), seq0_is_home=True,
                        rules=ardupilot_expected).ok


def run_once(kind: str, seed: int, retries: int = 5) -> dict:
    """One upload + verify of the 200-item mission; ``kind`` picks the vehicle timing and the link."""
    from mavplan.errors import LinkError
    from mavplan.link import Timeouts, connect, upload_mission
    from mavplan.link.testing.fake_vehicle import FakeVehicle, FakeVehicleConfig, sample_mission
    from mavplan.link.testing.fault_proxy import FaultProxy

    mission = sample_mission(N_ITEMS, seed=seed)
    old = sample_mission(N_ITEMS, seed=seed + 100000, alt_m=300.0)
    if kind == "fast30":
        cfg, loss = FakeVehicleConfig(request_interval_s=0.02), 0.30
        timeouts = Timeouts(default_s=0.1, item_s=0.02, retries=30, attempts=2)
    elif kind == "ardu10":
        cfg, loss, timeouts = FakeVehicleConfig(), 0.10, Timeouts(retries=retries)
    elif kind == "ardu30":
        cfg, loss, timeouts = FakeVehicleConfig(), 0.30, Timeouts(retries=retries)
    else:
        raise ValueError(kind)
    t0 = time.monotonic()
    with FakeVehicle.udp(cfg, mission=old.items) as v:
        port = int(v.url.rsplit(":", 1)[1])
        with FaultProxy(port, seed=seed, drop_up=loss, drop_down=loss, duplicate=0.05, reorder=0.05) as proxy:
            err = None
            late = False
            try:
                link = connect(proxy.url, heartbeat_timeout_s=20)
                try:
                    rep = upload_mission(link, mission, timeouts)
                    late = any("re-sent last item" in n for n in rep.notes)
                finally:
                    link.close()
            except LinkError as exc:
                err = f"{type(exc).__name__}: {exc}"
                late = "re-sent last item" in err
            dt = time.monotonic() - t0
        truth = _truth_ok(v, mission)
    return {"kind": kind, "seed": seed, "ok": err is None, "err": err, "truth": truth, "s": dt,
            "mismatch_exit": bool(err and err.startswith("MissionMismatchError")),
            "late_nack": late, "outside": v.errors_outside_transfer}


def _fake_times(vehicle_factory, mission, repeats: int) -> list[float]:
    from mavplan.link import Timeouts, connect, upload_mission

    times: list[float] = []
    with vehicle_factory() as v:
        link = connect(v.url, heartbeat_timeout_s=5)
        for _ in range(repeats):
            t0 = time.monotonic()
            upload_mission(link, mission, Timeouts())
            times.append(time.monotonic() - t0)
        link.close()
        assert _truth_ok(v, mission)
    return times


def clean_times(repeats: int = 7) -> tuple[list[float], list[float], list[float]]:
    """Upload + verify durations on a clean loopback link: (fake ArduPilot over UDP, over TCP, MAVSDK)."""
    from mavplan.link import Timeouts, connect, upload_mission
    from mavplan.link.testing.fake_vehicle import FakeVehicle, sample_mission
    from mavplan.link.transport import free_port

    mission = sample_mission(N_ITEMS)
    fake = _fake_times(FakeVehicle.udp, mission, repeats)
    fake_tcp = _fake_times(FakeVehicle.tcp, mission, repeats)
    sdk: list[float] = []
    try:
        import mavsdk
        from mavsdk import ComponentType, Configuration, Mavsdk
        from mavsdk.plugins.mission_raw_server import MissionRawServer
    except ImportError:
        return fake, fake_tcp, sdk
    mavsdk.log_subscribe(lambda *a: True)
    port = free_port()
    m = Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT))
    m.add_any_connection(f"udpin://127.0.0.1:{port}")
    server = MissionRawServer(m.server_component())
    server.subscribe_incoming_mission(lambda *a: None)
    link = connect(f"udpout:127.0.0.1:{port}", heartbeat_timeout_s=5)
    for _ in range(repeats):
        t0 = time.monotonic()
        upload_mission(link, mission, Timeouts())
        sdk.append(time.monotonic() - t0)
    link.close()
    m.destroy()
    return fake, fake_tcp, sdk


def lossy(kind: str, runs: int, workers: int, retries: int = 5) -> list[dict]:
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(run_once, [kind] * runs, range(1, runs + 1), [retries] * runs))


def report(title: str, results: list[dict], goal: str) -> None:
    n = len(results)
    verified = sum(r["ok"] for r in results)
    corrupted = sum(r["ok"] and not r["truth"] for r in results)
    honest_fail = sum((not r["ok"]) for r in results)
    times = [r["s"] for r in results if r["ok"]]
    med = f"{statistics.median(times):.1f} s" if times else "-"
    print(f"{title}: {verified}/{n} verified, {corrupted} corrupted (false successes), {honest_fail} failed "
          f"with an error, median verified time {med}, median run {statistics.median(r['s'] for r in results):.1f} s"
          f"  [{goal}]")
    kinds: dict[str, int] = {}
    for r in results:
        if r["err"]:
            key = r["err"].split(":")[0] + ": " + r["err"].split(": ", 2)[1][:60]
            kinds[key] = kinds.get(key, 0) + 1
    for k, c in sorted(kinds.items(), key=lambda kv: -kv[1])[:4]:
        print(f"    {c:3d} x {k}")
    late = [r for r in results if r.get("late_nack")]
    print(f"    final ACK lost, re-sent last item answered MAV_MISSION_ERROR (ArduPilot's rule): {len(late)} runs, "
          f"{sum(r['ok'] for r in late)} of them verified; items answered ERROR outside a transfer: "
          f"{sum(r.get('outside', 0) for r in results)} in all runs")
    sys.stdout.flush()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=100, help="runs per lossy figure (default 100)")
    ap.add_argument("--runs-ardu30", type=int, default=20, help="runs at 30 %% loss with ArduPilot timing")
    ap.add_argument("--workers", type=int, default=12, help="runs in parallel (mostly waiting on timers)")
    ap.add_argument("--ardu-retries", type=int, default=5,
                    help="protocol retries for the ArduPilot-timing figures (default 5, the spec's)")
    ap.add_argument("--only", choices=["clean", "fast30", "ardu10", "ardu30"], default=None)
    args = ap.parse_args()
    print(f"mission: {N_ITEMS} items; loopback UDP 127.0.0.1; fault proxy adds 5 % duplicates and 5 % reordering")
    if args.only in (None, "clean"):
        fake, fake_tcp, sdk = clean_times()
        print(f"clean upload + verify, fake ArduPilot (UDP): median {statistics.median(fake):.3f} s "
              f"(min {min(fake):.3f}, max {max(fake):.3f}, 7 runs)  [goal <= 1 s]")
        print(f"clean upload + verify, fake ArduPilot (TCP): median {statistics.median(fake_tcp):.3f} s "
              f"(min {min(fake_tcp):.3f}, max {max(fake_tcp):.3f}, 7 runs)")
        if sdk:
            print(f"clean upload + verify, MAVSDK MissionRawServer: median {statistics.median(sdk):.3f} s "
                  f"(min {min(sdk):.3f}, max {max(sdk):.3f}, 7 runs)")
        sys.stdout.flush()
    if args.only in (None, "fast30"):
        t0 = time.monotonic()
        res = lossy("fast30", args.runs, args.workers)
        report(f"30 % loss each way, fast re-requesting vehicle (20 ms), {args.runs} seeds", res,
               "goal 100/100 verified, 0 corrupted")
        print(f"    (wall {time.monotonic() - t0:.0f} s with {args.workers} in parallel)")
    if args.only in (None, "ardu10"):
        t0 = time.monotonic()
        res = lossy("ardu10", args.runs, max(args.workers, 16), args.ardu_retries)
        report(f"10 % loss each way, ArduPilot timing (1 s re-request, 8 s cancel), {args.ardu_retries} retries, "
               f"{args.runs} seeds", res,
               "goal 100/100 verified, 0 false successes")
        print(f"    (wall {time.monotonic() - t0:.0f} s)")
    if args.only in (None, "ardu30"):
        t0 = time.monotonic()
        res = lossy("ardu30", args.runs_ardu30, max(args.workers, args.runs_ardu30), args.ardu_retries)
        report(f"30 % loss each way, ArduPilot timing, {args.ardu_retries} retries, {args.runs_ardu30} seeds", res,
               "goal 0 false successes")
        mixed = sum(r["mismatch_exit"] for r in res)
        print(f"    of the failures, {mixed} reported a mixed/different mission on board (exit 7)")
        print(f"    (wall {time.monotonic() - t0:.0f} s)")


if __name__ == "__main__":
    main()
