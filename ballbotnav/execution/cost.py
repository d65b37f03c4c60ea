"""What a run costs, known before it starts.

A runaway request (a duration of years, ``control.rate`` at its maximum, a recording larger
than the machine) is refused up front with its price rather than left to hang or exhaust the
memory. :class:`RunCost` counts a run's control steps and prices them two ways, each with its
limit:

- **the executor's**: robot-steps (robots x steps, at most :data:`MAX_ROBOT_STEPS`, a quarter
  of an hour of the compiled loop) and recorded steps (at most :data:`MAX_RECORDED_STEPS`);
- **the simulation job's** (``ballbotnav simulate``): the memory of recording one robot's run
  and writing every ``every``-th step of it to ``trajectory.csv``, within
  :data:`MEMORY_BUDGET`; it also says the longest duration that fits.

The byte counts were measured with tracemalloc on the paper run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ballbotnav.errors import InputError, Problem

__all__ = ["MAX_RECORDED_STEPS", "MAX_ROBOT_STEPS", "MEMORY_BUDGET", "RunCost"]

MAX_ROBOT_STEPS = 1_000_000_000
"""Most robot control steps (robots x steps) a run may take."""
MAX_RECORDED_STEPS = 2_000_000
"""Most control steps a recorded run may take (136 bytes each: about 270 MB)."""
MEMORY_BUDGET = 2**30
"""Bytes the simulation job's recording and trajectory file may need."""

_RECORD_BYTES = 136  # per recorded step: state, torque, desired lean, reference, policy
_PEAK_BYTES_PER_STEP = 1600  # the simulation job's recording while the run goes (1.56 kB)
_KEPT_BYTES_PER_STEP = 150  # what it keeps per step once the run is over (140 B)
_BYTES_PER_ROW = 1700  # per trajectory.csv row while the file is made (1.68 kB)


@dataclass(frozen=True)
class RunCost:
    """A run of ``duration`` [s] at ``rate`` [Hz] for ``robots`` robots."""

    duration: float
    rate: float
    robots: int = 1

    @property
    def steps(self) -> int:
        """Control steps of each robot."""
        return math.ceil(self.duration * self.rate)

    def __str__(self) -> str:
        cost = f"{self.duration:g} s at {self.rate:g} Hz is {self.steps:.3g} control steps"
        return f"{cost} for each of {self.robots} robots" if self.robots > 1 else cost

    def check_execution(self, record: bool) -> None:
        """Refuse (:class:`InputError` on ``duration``) a run past the executor's limits."""
        if self.steps * self.robots > MAX_ROBOT_STEPS:
            self._refuse("", f"the {MAX_ROBOT_STEPS:.0e} a run may take")
        if record and self.steps * self.robots > MAX_RECORDED_STEPS:
            size = self.steps * self.robots * _RECORD_BYTES / 1e6
            limit = f"the {MAX_RECORDED_STEPS:.0e} a recorded run may take"
            self._refuse(f" ({size:.3g} MB recorded)", limit)

    def simulation_memory(self, every: int) -> float:
        """Bytes the simulation job needs to record the run and write every ``every``-th
        step of it."""
        return self.steps * self._bytes_per_step(every)

    def longest_simulation(self, every: int) -> float:
        """The longest duration [s] whose simulation job fits in :data:`MEMORY_BUDGET`."""
        return MEMORY_BUDGET // self._bytes_per_step(every) / self.rate

    @staticmethod
    def _bytes_per_step(every: int) -> float:
        return max(_PEAK_BYTES_PER_STEP, _KEPT_BYTES_PER_STEP + _BYTES_PER_ROW / every)

    def _refuse(self, detail: str, limit: str) -> None:
        message = f"{self}{detail}, more than {limit}: shorten the duration or lower control.rate"
        raise InputError([Problem("execution", "duration", message)])
