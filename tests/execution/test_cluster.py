"""The dask.distributed engine gives the in-process results exactly: on a LocalCluster of 2
worker processes, and when one worker is killed mid-run (its tasks are recomputed)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest

from ballbotnav.dynamics.model import Ballbot
from ballbotnav.execution.convergence import verify_domains
from ballbotnav.execution.montecarlo import DaskEngine
from ballbotnav.geometry.domains import Domain

pytest.importorskip("distributed")


SETTINGS = {"samples": 12, "seed": 7, "block_size": 3}


@pytest.mark.slow
def test_the_in_process_engine_does_not_import_distributed() -> None:
    code = (
        "import sys, numpy as np\n"
        "from ballbotnav.cli import cli\n"
        "from ballbotnav.execution.convergence import verify_domains\n"
        "assert 'distributed' not in sys.modules and 'dask' not in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=os.getcwd())


@pytest.mark.slow
def test_two_workers_and_a_killed_worker_give_the_in_process_result(
    bot: Ballbot, stop_pair: tuple[Domain, Domain]
) -> None:
    expected = verify_domains(bot, stop_pair, **SETTINGS)
    with DaskEngine(workers=2) as engine:
        assert verify_domains(bot, stop_pair, engine=engine, **SETTINGS) == expected
        pids = engine.client.run(os.getpid)
        assert len(pids) == 2
        killed = []

        def kill_one(done: int, total: int) -> None:
            if done == 1 and not killed:
                victim = next(iter(pids.values()))
                os.kill(victim, signal.SIGKILL)
                killed.append(victim)

        again = verify_domains(bot, stop_pair, engine=engine, progress=kill_one, **SETTINGS)
        assert killed
        assert again == expected
