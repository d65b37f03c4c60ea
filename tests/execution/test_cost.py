"""The up-front price of a run (``execution/cost.py``): its steps, the executor's limits at
their boundaries and the simulation job's memory budget."""

from __future__ import annotations

import pytest

from ballbotnav.errors import InputError
from ballbotnav.execution.cost import MAX_RECORDED_STEPS, MAX_ROBOT_STEPS, MEMORY_BUDGET, RunCost


def test_steps_are_whole_control_steps_rounded_up():
    assert RunCost(1.0, 500.0).steps == 500
    assert RunCost(1.001, 500.0).steps == 501


def test_the_executor_takes_its_limits_exactly_and_refuses_one_step_more():
    rate = 1000.0
    robots = MAX_ROBOT_STEPS // 10**6
    RunCost(10**6 / rate, rate, robots).check_execution(record=False)
    with pytest.raises(InputError) as err:
        RunCost((10**6 + 1) / rate, rate, robots).check_execution(record=False)
    (problem,) = err.value.problems
    assert problem.field == "duration" and f"for each of {robots} robots" in problem.message
    RunCost(MAX_RECORDED_STEPS / rate, rate).check_execution(record=True)
    RunCost((MAX_RECORDED_STEPS + 1) / rate, rate).check_execution(record=False)
    with pytest.raises(InputError, match="MB recorded"):
        RunCost((MAX_RECORDED_STEPS + 1) / rate, rate).check_execution(record=True)


@pytest.mark.parametrize("every", [1, 10, 1000])
def test_the_longest_simulation_is_the_longest_that_fits_the_memory_budget(every):
    rate = 500.0
    longest = RunCost(1.0, rate).longest_simulation(every)
    assert RunCost(longest, rate).simulation_memory(every) <= MEMORY_BUDGET
    assert RunCost(longest + 1.0 / rate, rate).simulation_memory(every) > MEMORY_BUDGET


def test_writing_fewer_rows_costs_less_memory_but_never_less_than_the_running_recording():
    cost = RunCost(100.0, 500.0)
    assert cost.simulation_memory(1) > cost.simulation_memory(10)
    assert cost.simulation_memory(10) == cost.simulation_memory(1000) > 0
