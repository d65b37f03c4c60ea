"""How verify_domains drives an engine: every policy goes on to its next look as soon as its
own blocks are in, and the order the blocks finish in changes no result."""

from __future__ import annotations

import pytest

from ballbotnav.dynamics.model import Ballbot
from ballbotnav.execution.convergence import verify_domains
from ballbotnav.execution.montecarlo import BlockResult, InProcessEngine


class OrderedEngine(InProcessEngine):
    """Runs the pending task that ``first`` ranks lowest, so tasks finish in an order of the
    test's choosing; logs every submission with the ids of the tasks still pending then."""

    def __init__(self, first, fn=None) -> None:
        super().__init__()
        self.first, self.fn = first, fn
        self.pending: list = []
        self.log: list[tuple[str, int, frozenset[str]]] = []

    def submit(self, fn, tasks):
        waiting = frozenset(t.domain.id for _, t in self.pending)
        self.log += [(t.domain.id, t.index, waiting) for t in tasks]
        self.pending += [(self.fn or fn, t) for t in tasks]

    def completed(self):
        while self.pending:
            self.pending.sort(key=lambda item: self.first(item[1]))
            fn, task = self.pending.pop(0)
            yield task, fn(task)


def _made_up(block) -> BlockResult:
    """A block's counts without physics: A always converges, B in 96 of 100 (the
    sequential rule cannot decide it before its last look)."""
    failed = 0 if block.domain.id == "A" else round(0.04 * block.count)
    return BlockResult(block.count, block.count - failed, failed, 0, 1.0)


def test_a_policy_goes_on_to_its_next_look_while_another_s_first_look_still_runs(
    bot: Ballbot, stop_pair
):
    a_last = OrderedEngine(lambda t: (t.domain.id == "A", t.index), fn=_made_up)
    checks = verify_domains(bot, stop_pair, samples=None, max_samples=400, engine=a_last)
    looks = [(index, waiting) for pid, index, waiting in a_last.log if pid == "B"]
    # B's later looks were asked for while A's first look had not finished.
    assert len(looks) > 1 and all("A" in waiting for _, waiting in looks[1:])
    assert [c.samples for c in checks] == [100, 400]
    assert [c.verdict for c in checks] == ["verified", "undecided"]


def test_the_order_blocks_finish_in_changes_no_result(bot: Ballbot, stop_pair):
    settings = {"samples": 12, "seed": 7, "block_size": 3, "lean": None}
    in_order = verify_domains(bot, stop_pair, **settings)
    backwards = OrderedEngine(lambda t: (-t.index, t.domain.id != "B"))
    assert verify_domains(bot, stop_pair, engine=backwards, **settings) == in_order


def test_an_interrupted_check_leaves_the_engine_clean_for_the_next(
    bot: Ballbot, stop_pair, monkeypatch
):
    from ballbotnav.execution import convergence

    monkeypatch.setattr(convergence, "run_block", _made_up)
    engine = InProcessEngine()
    settings = {"samples": None, "max_samples": 400}

    def interrupt(done: int, total: int) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        verify_domains(bot, stop_pair, engine=engine, progress=interrupt, **settings)
    again = verify_domains(bot, stop_pair, engine=engine, **settings)
    assert again == verify_domains(bot, stop_pair, **settings)


class LosingEngine(InProcessEngine):
    """Takes tasks and never runs them."""

    def completed(self):
        return iter(())


def test_an_engine_that_loses_tasks_is_an_error_not_a_hang(bot: Ballbot, stop_pair):
    with pytest.raises(RuntimeError, match="blocks undone"):
        verify_domains(bot, stop_pair[:1], samples=10, engine=LosingEngine())
