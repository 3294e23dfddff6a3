"""What the signed-session challenge costs: connect (heartbeat, and with a key the TIMESYNC challenge) plus
a 200-item upload with read-back, against the fake ArduPilot over loopback UDP, unsigned vs signed.

    .venv/bin/python bench/signing_session.py [--runs 7]

Prints the median connect time and the median connect + upload + verify time of each, and their ratio, all
from the same run (alternating unsigned/signed so machine load hits both alike).
"""

from __future__ import annotations

import argparse
import statistics
import time

KEY = bytes(range(32))


def once(signed: bool) -> tuple[float, float]:
    from mavplan.link import Timeouts, connect, upload_mission
    from mavplan.link.testing.fake_vehicle import FakeVehicle, FakeVehicleConfig
    from mavplan.link.testing.sample import sample_mission

    key = KEY if signed else None
    cfg = FakeVehicleConfig(heartbeat_interval_s=0.2, request_interval_s=0.05, signing_key=key)
    mission = sample_mission(200, seed=1)
    with FakeVehicle.udp(cfg) as v:
        t0 = time.perf_counter()
        link = connect(v.url, signing_key=key, heartbeat_timeout_s=5)
        t1 = time.perf_counter()
        try:
            assert upload_mission(link, mission, Timeouts()).verified["mission"] == 200
            assert (link.session is not None) == signed
        finally:
            link.close()
        t2 = time.perf_counter()
    return t1 - t0, t2 - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=7)
    n = ap.parse_args().runs
    res: dict[bool, list[tuple[float, float]]] = {False: [], True: []}
    for _ in range(n):
        for signed in (False, True):
            res[signed].append(once(signed))
    med = {s: (statistics.median(c for c, _ in r), statistics.median(t for _, t in r)) for s, r in res.items()}
    for s in (False, True):
        print(f"{'signed  ' if s else 'unsigned'}: connect median {med[s][0] * 1000:7.1f} ms, connect + 200-item "
              f"upload + verify median {med[s][1] * 1000:7.1f} ms ({n} runs)")
    print(f"signed / unsigned: connect x{med[True][0] / med[False][0]:.2f}, whole upload x{med[True][1] / med[False][1]:.2f}")


if __name__ == "__main__":
    main()
