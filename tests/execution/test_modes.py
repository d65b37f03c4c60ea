"""The hybrid controller's state machine: what a robot does with the answer to a request for a
path (Sec. IV-D/E and the recovery and waiting rules), one transition at a time."""

from __future__ import annotations

import pytest

from ballbotnav.execution.modes import Action, Ask, Mode, Outcome, Trigger, transition


def _after(
    mode: Mode, ask: Ask, *, path=False, blocking=False, returned=False, shortcut=False
) -> Action:
    return transition(
        mode, ask, path=path, blocking_explains=blocking, returned=returned, shortcut=shortcut
    )


@pytest.mark.parametrize("mode", list(Mode))
@pytest.mark.parametrize("ask", list(Ask))
def test_a_path_is_always_followed(mode: Mode, ask: Ask) -> None:
    assert _after(mode, ask, path=True, blocking=True, returned=True) is Action.FOLLOW
    assert _after(mode, ask, path=True, returned=True, shortcut=True) is Action.FOLLOW


@pytest.mark.parametrize("ask", list(Ask))
def test_a_settled_robot_takes_a_shortcut_once(ask: Ask) -> None:
    """A settled robot with a path whose rest point nearby is much cheaper to start from goes
    there first, once; a robot asking for any other reason follows its path."""
    want = Action.GO_TO_REST if ask is Ask.SETTLED else Action.FOLLOW
    assert _after(Mode.RECOVERING, ask, path=True, shortcut=True) is want
    assert _after(Mode.RECOVERING, ask, path=True, shortcut=False) is Action.FOLLOW


def test_a_robot_thrown_off_its_path_stops_where_it_is() -> None:
    assert _after(Mode.FOLLOWING, Ask.STRAYED) is Action.HOLD


def test_a_settled_robot_goes_to_a_rest_point_once_then_is_lost() -> None:
    assert _after(Mode.RECOVERING, Ask.SETTLED) is Action.GO_TO_REST
    assert _after(Mode.RECOVERING, Ask.SETTLED, returned=True) is Action.LOST


def test_blocking_makes_a_robot_wait_and_keeps_a_waiting_one_waiting() -> None:
    for ask in (Ask.LOOK, Ask.STRAYED, Ask.SETTLED):
        assert _after(Mode.FOLLOWING, ask, blocking=True) is Action.WAIT
    assert _after(Mode.RECOVERING, Ask.SETTLED, blocking=True) is Action.WAIT
    assert _after(Mode.WAITING, Ask.LOOK, blocking=True) is Action.KEEP


def test_a_wait_the_blocking_no_longer_explains_ends_in_station_keeping() -> None:
    assert _after(Mode.WAITING, Ask.LOOK) is Action.STOP_WAITING


def test_no_path_at_the_start_or_at_a_look_is_lost() -> None:
    assert _after(Mode.HOLDING, Ask.START) is Action.LOST
    assert _after(Mode.FOLLOWING, Ask.LOOK) is Action.LOST


def test_the_compiled_loop_takes_its_modes_triggers_and_outcomes_from_the_enums() -> None:
    """loop.py re-declared them as bare ints, and nothing tied them to the enums: a member
    renumbered here would have changed its meaning in the compiled code only."""
    import ast
    import inspect

    from ballbotnav.execution import loop

    members = {m.name: m for enum in (Mode, Trigger, Outcome) for m in enum}
    tree = ast.parse(inspect.getsource(loop))
    mirrored = {}
    for node in tree.body:
        if isinstance(node, ast.Assign):
            for target in node.targets:
                names = target.elts if isinstance(target, ast.Tuple) else [target]
                for name in names:
                    if isinstance(name, ast.Name) and name.id.lstrip("_") in members:
                        mirrored[name.id] = node.value
    used = {"_FOLLOWING", "_RECOVERING", "_WAITING", "_DONE", "_ENTERED", "_STRAYED"}
    used |= {"_SETTLED", "_RUNNING", "_REACHED", "_FELL", "_COLLISION", "_DIVERGED"}
    assert used <= set(mirrored)
    for name, value in mirrored.items():
        assert getattr(loop, name) == members[name.lstrip("_")], name
        literals = [n for n in ast.walk(value) if isinstance(n, ast.Constant)]
        assert not any(isinstance(n.value, int) for n in literals), f"{name}: a bare int"
