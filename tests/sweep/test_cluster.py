"""``mavplan sweep --scheduler tcp://...`` on a real dask.distributed scheduler and worker, started here as
separate processes on 127.0.0.1 (the `dask scheduler` / `dask worker` programs), gives the serial loop's rows."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time

import pytest

from mavplan.cli import main
from mavplan.sweep import results as res

from conftest import MISSIONS

pytestmark = [pytest.mark.slow, pytest.mark.sim, pytest.mark.link]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for_worker(address: str, timeout_s: float = 60.0) -> None:
    from distributed import Client

    with Client(address, timeout="20s") as client:
        client.wait_for_workers(1, timeout=timeout_s)


@pytest.fixture
def cluster(tmp_path):
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))  # the worker imports this mavplan
    log = open(tmp_path / "cluster.log", "w")
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                               "--port", str(port), "--no-dashboard"], stdout=log, stderr=log, env=env)]
    try:
        deadline = time.monotonic() + 30
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                if time.monotonic() > deadline or procs[0].poll() is not None:
                    raise RuntimeError("the dask scheduler did not start: " + (tmp_path / "cluster.log").read_text())
                time.sleep(0.2)
        procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                                       "--nworkers", "1", "--no-dashboard", "--host", "127.0.0.1"],
                                      stdout=log, stderr=log, env=env, cwd=tmp_path))
        _wait_for_worker(address)
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
        log.close()


def test_sweep_through_an_existing_cluster_gives_the_serial_rows(tmp_path, cluster, capsys):
    argv = ["sweep", str(MISSIONS / "paper-2.toml"), "--seeds", "2", "--wind", "0:6", "--turbulence",
            "none,moderate", "--no-plots", "--quiet", "--batch-size", "1"]
    assert main(argv + ["--out", str(tmp_path / "remote"), "--scheduler", cluster]) == 0
    assert main(argv + ["--out", str(tmp_path / "serial"), "--scheduler", "serial"]) == 0
    remote = res.ResultsFile(tmp_path / "remote" / "flights.csv").read()
    assert len(remote) == 4 and all(r["status"] in ("pass", "fail") for r in remote)
    assert (tmp_path / "remote" / "flights.csv").read_text() == (tmp_path / "serial" / "flights.csv").read_text()
    # the flights ran in the worker process: it imported the engine and JSBSim
    from distributed import Client

    def loaded() -> list[bool]:
        return ["mavplan.sweep.engine" in sys.modules, "jsbsim" in sys.modules]

    with Client(cluster, timeout="20s") as client:
        assert list(client.run(loaded).values()) == [[True, True]]


def test_an_address_where_no_scheduler_answers_is_one_line(tmp_path, capsys):
    port = _free_port()
    argv = ["sweep", str(MISSIONS / "paper-2.toml"), "--seeds", "1", "--turbulence", "none", "--no-plots", "--quiet",
            "--out", str(tmp_path / "o"), "--scheduler", f"tcp://127.0.0.1:{port}"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "no Dask scheduler answers" in err and err.count("\n") == 1


def test_a_killed_workers_flights_are_flown_again(cluster):
    """SIGKILL the worker process after the first batch: its nanny starts a new one, the scheduler gives the lost
    batches to it, and every flight comes back, identical to the serial loop's."""
    import signal

    from distributed import Client

    from conftest import _paper
    from mavplan.mission.build import build_mission
    from mavplan.sweep.draws import Range, weather_grid
    from mavplan.sweep.engine import FlightTask, fly_many

    scenario, traj = _paper(2)
    mission = build_mission(scenario, traj)
    tasks = [FlightTask("paper-2", scenario, mission, mission.params, w)
             for w in weather_grid(range(4), ("light",), Range(0.0, 6.0), Range(0.0, 360.0))]
    with Client(cluster, timeout="20s") as client:
        pids = list(client.run(os.getpid).values())
    assert len(pids) == 1
    killed: list[int] = []

    def kill_once(pairs):
        if not killed:
            os.kill(pids[0], signal.SIGKILL)
            killed.append(pids[0])

    remote = fly_many(tasks, scheduler=cluster, batch_size=1, on_batch=kill_once)
    assert killed
    with Client(cluster, timeout="20s") as client:
        assert list(client.run(os.getpid).values()) != pids       # a new worker process flew the rest
    serial = fly_many(tasks, scheduler="serial")
    assert [(r.seed, r.min_clearance_m, r.goal_miss_m) for r in remote] == \
           [(r.seed, r.min_clearance_m, r.goal_miss_m) for r in serial]
