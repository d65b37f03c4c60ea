"""The dask.distributed engine gives the in-process results exactly: on a LocalCluster of 2
worker processes, and when one worker is killed mid-run (its tasks are recomputed)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from ballbotnav.cli import cli
from ballbotnav.dynamics.model import Ballbot
from ballbotnav.execution.convergence import verify_domains
from ballbotnav.execution.montecarlo import CONNECT_TIMEOUT, ClusterError, DaskEngine
from ballbotnav.geometry.domains import Domain
from ballbotnav.io.files import data_path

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


@pytest.mark.parametrize(
    ("address", "why"),
    [("tcp://127.0.0.1:1", "no answer within"), ("nonsense", "not a scheduler address")],
)
def test_an_unreachable_scheduler_is_a_cluster_error_naming_its_address(address, why) -> None:
    started = time.perf_counter()
    with pytest.raises(ClusterError) as raised, DaskEngine(scheduler=address, connect_timeout=1):
        pass
    assert raised.value.address == address
    assert address in str(raised.value) and why in str(raised.value)
    assert time.perf_counter() - started < 3.0
    assert CONNECT_TIMEOUT <= 5.0  # the command line's wait is short too


def test_check_domains_on_an_unreachable_scheduler_is_bad_input_exit_2(tmp_path) -> None:
    """Exit 1 would say that the verification ran and failed; it never started."""
    maps = Path(data_path("maps", "paper.yaml")).parent
    args = ["check-domains", str(maps / "paper.yaml"), str(maps / "paper-policies.yaml")]
    args += ["--samples", "10", "--scheduler", "tcp://127.0.0.1:1", "--cache", str(tmp_path)]
    result = CliRunner().invoke(cli, [*args, "-q"])
    assert result.exit_code == 2, result.output
    (line,) = result.stderr.splitlines()
    assert line.startswith(
        "error: --scheduler: cannot reach the Dask scheduler at tcp://127.0.0.1:1"
    )
