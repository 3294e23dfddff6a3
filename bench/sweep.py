"""The sweep's figures: 1,000 flights of paper-2 (three turbulence levels, wind 0–8 m/s from 0–360°).

    nice python bench/sweep.py [--flights 1000] [--out /tmp/sweep-bench]

1. The same tasks flown three ways, each timed from the call to the last result: a plain loop in this process
   (``scheduler="serial"``, no Dask), a LocalCluster of 1 worker and one of 2 workers (started before the clock,
   start-up reported apart; ``fly_many`` reaches it by its address, the ``--scheduler`` path).  Printed: wall
   times, the 1→2 worker speed-up, flights/s per worker against the plain loop (Dask's overhead), the CPU seconds
   of each (workers, plus this process, which runs the local scheduler; less sensitive to other load than wall
   time), and whether the three gave identical rows.
2. ``mavplan sweep`` run as a program: once uninterrupted, once interrupted with SIGINT (Ctrl-C) when about 40 %
   of the flights are in flights.csv and then run again with ``--resume``; flights.csv and the table of the two
   are compared byte for byte.  The table of the uninterrupted run is printed.
Timings go to OUT/timings.csv.  On a shared machine the absolute figures are noisy; the ratios come from one run.
"""

from __future__ import annotations

import os

# Single-threaded BLAS here too, as dask.distributed sets for its worker processes (OMP/MKL/OPENBLAS_NUM_THREADS=1):
# without it the plain loop's OpenBLAS threads spin on the tiny arrays of a flight and cost ~35 % more CPU per
# flight on these 2 cores, which reads as a Dask *gain*.  Set before numpy is imported.
for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import csv  # noqa: E402
import math  # noqa: E402
import signal  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "missions" / "paper-2.toml"
LEVELS = ("none", "light", "moderate")


def _timed(label: str, fn):
    t0 = time.perf_counter()
    out = fn()
    wall = time.perf_counter() - t0
    print(f"  {label}: {wall:.1f} s", flush=True)
    return out, wall


def _worker_cpu_s(client) -> float:
    import psutil

    def cpu() -> float:
        t = psutil.Process().cpu_times()
        return t.user + t.system

    return sum(client.run(cpu).values())


def engine_figures(n_seeds: int, reverse: bool = False) -> list[dict]:
    import logging

    from distributed import Client, LocalCluster

    from mavplan.sweep import results as res
    from mavplan.sweep.campaign import SweepSettings, load_input, tasks_for
    from mavplan.sweep.draws import Range
    from mavplan.sweep.engine import fly_many

    inp = load_input(SCENARIO)
    tasks = tasks_for([inp], SweepSettings(n_seeds, Range(0.0, 8.0), Range(0.0, 360.0), LEVELS))
    n = len(tasks)
    print(f"{n} flights of paper-2 ({n_seeds} seeds x {', '.join(LEVELS)}; wind uniform 0-8 m/s from 0-360 deg)")
    def plain() -> tuple[list, float, float]:
        c0 = time.process_time()
        out, wall = _timed("plain loop, this process", lambda: fly_many(tasks, scheduler="serial"))
        return out, wall, time.process_time() - c0

    if not reverse:
        serial, t0, cpu0 = plain()
    runs = {}
    for w in (1, 2):
        t_up = time.perf_counter()
        with LocalCluster(n_workers=w, threads_per_worker=1, dashboard_address=None,
                          silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
            t_up = time.perf_counter() - t_up
            before, c_main = _worker_cpu_s(client), time.process_time()
            out, wall = _timed(f"Dask LocalCluster, {w} worker(s) (started in {t_up:.1f} s, not counted)",
                               lambda: fly_many(tasks, scheduler=cluster.scheduler_address))
            cpu = _worker_cpu_s(client) - before + (time.process_time() - c_main)
        runs[w] = (out, wall, cpu, t_up)
    if reverse:  # the plain loop last: is a difference Dask's, or the order's (the load on shared cores drifts)?
        serial, t0, cpu0 = plain()
    (one, t1, cpu1, up1), (two, t2, cpu2, up2) = runs[1], runs[2]
    rows = [[res.row_of(t.label, t.weather, r) for t, r in zip(tasks, out)] for out in (serial, one, two)]
    same = rows[0] == rows[1] == rows[2]
    for name, other in (("1 worker", rows[1]), ("2 workers", rows[2])):
        diff = [a["seed"] + "/" + a["turbulence"] for a, b in zip(rows[0], other) if a != b]
        if diff:
            print(f"  {len(diff)} rows of {name} differ from the plain loop's, e.g. {diff[:3]}")
    sim_s = sum(getattr(r, "sim_time_s", 0.0) for r in serial)
    print(f"  speed-up 1 -> 2 workers (wall): {t1 / t2:.2f}x (goal >= 1.8)")
    print(f"  flights/s per worker (wall): plain loop {n / t0:.2f}, Dask 1 worker {n / t1:.2f} (overhead "
          f"{100 * (t1 / t0 - 1):+.1f} %), Dask 2 workers {n / t2 / 2:.2f} per worker "
          f"(overhead {100 * (2 * t2 / t0 - 1):+.1f} %); goal <= 10 %")
    print(f"  CPU seconds (workers + this process with the scheduler): plain loop {cpu0:.1f}, Dask 1 worker "
          f"{cpu1:.1f} ({100 * (cpu1 / cpu0 - 1):+.1f} %), Dask 2 workers {cpu2:.1f} ({100 * (cpu2 / cpu0 - 1):+.1f} %)")
    print(f"  simulated {sim_s:.0f} s of flight ({sim_s / cpu0:.0f}x real time per CPU second); rows identical "
          f"across the three runs: {same}")

    def row(run, w, wall, cpu, up=""):
        return {"run": run, "workers": w, "flights": n, "wall_s": round(wall, 2), "cpu_s": round(cpu, 2),
                "startup_s": up if up == "" else round(up, 2), "flights_per_s_per_worker": round(n / wall / w, 3),
                "note": ""}

    out_rows = [row("plain_loop", 1, t0, cpu0), row("dask_local", 1, t1, cpu1, up1), row("dask_local", 2, t2, cpu2, up2)]
    out_rows.append({**row("rows_identical", 1, t0, cpu0), "wall_s": "", "cpu_s": "", "flights_per_s_per_worker": "",
                     "workers": "", "note": f"identical={int(same)}"})
    return out_rows


def _sweep_cmd(out: Path, n_seeds: int, *extra: str) -> list[str]:
    return [sys.executable, "-m", "mavplan", "sweep", str(SCENARIO), "--seeds", str(n_seeds), "--wind", "0:8",
            "--wind-dir-deg", "0:360", "--turbulence", ",".join(LEVELS), "--out", str(out), "--workers", "2",
            "--quiet", *extra]


def _lines(path: Path) -> int:
    try:
        return max(0, path.read_text().count("\n") - 1)
    except FileNotFoundError:
        return 0


def cli_figures(out: Path, n_seeds: int) -> list[dict]:
    n = n_seeds * len(LEVELS)
    whole, cut = out / "whole", out / "cut"
    t0 = time.perf_counter()
    subprocess.run(_sweep_cmd(whole, n_seeds, "--force"), check=True)
    t_whole = time.perf_counter() - t0
    print(f"  mavplan sweep uninterrupted: {t_whole:.1f} s (plan, cluster, flights, pictures)")
    t0 = time.perf_counter()
    # SIGINT's default disposition in the child, as from a terminal: a shell's background job (`cmd &`) starts with
    # SIGINT ignored, and a Python started so never turns it into KeyboardInterrupt
    proc = subprocess.Popen(_sweep_cmd(cut, n_seeds, "--force", "--no-plots"),
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    while proc.poll() is None and _lines(cut / "flights.csv") < 0.4 * n:
        time.sleep(0.2)
    at_signal, running = _lines(cut / "flights.csv"), proc.poll() is None
    proc.send_signal(signal.SIGINT)
    rc = proc.wait(timeout=120)
    kept = _lines(cut / "flights.csv")
    print(f"  SIGINT sent with {at_signal} rows in flights.csv (process still running: {running})", flush=True)
    subprocess.run(_sweep_cmd(cut, n_seeds, "--resume"), check=True)
    t_cut = time.perf_counter() - t0
    same_rows = (whole / "flights.csv").read_bytes() == (cut / "flights.csv").read_bytes()
    same_table = (whole / "table.txt").read_bytes() == (cut / "table.txt").read_bytes()
    print(f"  interrupted (exit {rc}) with {kept} of {n} flights kept, resumed: {t_cut:.1f} s in all; "
          f"flights.csv identical: {same_rows}; table identical: {same_table}")
    print()
    print((whole / "table.txt").read_text())
    blank = {"cpu_s": "", "startup_s": "", "flights_per_s_per_worker": ""}
    return [
        {"run": "cli_uninterrupted", "workers": 2, "flights": n, "wall_s": round(t_whole, 2), **blank, "note": ""},
        {"run": "cli_interrupted_resumed", "workers": 2, "flights": n, "wall_s": round(t_cut, 2), **blank,
         "note": f"kept {kept} at the interrupt; rows identical {int(same_rows)}; table identical {int(same_table)}"},
    ]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flights", type=int, default=1000, help="about this many flights (default 1000)")
    ap.add_argument("--out", default="/tmp/sweep-bench", help="folder for the sweeps and timings.csv")
    ap.add_argument("--skip-cli", action="store_true", help="only the engine figures")
    ap.add_argument("--reverse", action="store_true", help="fly the plain loop after the Dask runs, not before")
    ap.add_argument("--only-cli", action="store_true", help="only the mavplan sweep runs (uninterrupted, resumed)")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    n_seeds = max(1, math.ceil(args.flights / len(LEVELS)))
    print(f"{os.cpu_count()} cores; load average {os.getloadavg()[0]:.1f} at the start")
    rows = [] if args.only_cli else engine_figures(n_seeds, args.reverse)
    if not args.skip_cli:
        rows += cli_figures(out, n_seeds)
    print(f"load average {os.getloadavg()[0]:.1f} at the end")
    with open(out / "timings.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=["run", "workers", "flights", "wall_s", "cpu_s", "startup_s",
                                           "flights_per_s_per_worker", "note"])
        w.writeheader()
        w.writerows(rows)
    print(f"timings: {out / 'timings.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
