"""Typed exceptions of the library; only the CLI turns them into messages and exit codes."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

__all__ = [
    "BallbotnavError",
    "InputError",
    "NoPlanError",
    "PlanningError",
    "Problem",
    "field_path",
]

_LONGEST_KEY = 40  # characters of a key shown in a field path


class BallbotnavError(Exception):
    """Base class of every error ballbotnav raises on purpose."""


@dataclass(frozen=True)
class Problem:
    """One thing wrong with one input: the file, the field inside it and what is wrong.

    ``field`` uses the path notation of the file formats, e.g. ``obstacles[2].polygon``;
    it is empty when the problem concerns the whole file.
    """

    source: str
    field: str
    message: str

    def __str__(self) -> str:
        if self.field:
            return f"{self.source}: {self.field}: {self.message}"
        return f"{self.source}: {self.message}"


def field_path(parts: Iterable[Any]) -> str:
    """Format a JSON path as the file formats document it: ``obstacles[2].polygon``.

    A key longer than a few dozen characters is cut (``kkk...``): a field never quotes 100 kB.
    """
    out = ""
    for part in parts:
        if isinstance(part, int):
            out += f"[{part}]"
            continue
        key = str(part)
        if len(key) > _LONGEST_KEY:
            key = key[: _LONGEST_KEY - 3] + "..."
        out += f".{key}" if out else key
    return out


class InputError(BallbotnavError, ValueError):
    """Bad input: every problem found in the inputs, not only the first."""

    def __init__(self, problems: Iterable[Problem]) -> None:
        self.problems: tuple[Problem, ...] = tuple(problems)
        if not self.problems:
            raise ValueError("InputError needs at least one problem")
        super().__init__("\n".join(str(p) for p in self.problems))

    @classmethod
    def single(cls, source: str, field: str, message: str) -> InputError:
        """An InputError holding one problem."""
        return cls([Problem(source, field, message)])


class PlanningError(BallbotnavError, ValueError):
    """A planner was asked for something it cannot deliver (e.g. no feasible duration)."""


class NoPlanError(BallbotnavError):
    """No sequence of policies takes the start to the goal.

    ``reason`` is one of ``start-not-covered``, ``goal-not-covered`` or ``no-path``.
    """

    REASONS = ("start-not-covered", "goal-not-covered", "no-path")

    def __init__(self, reason: str, message: str) -> None:
        if reason not in self.REASONS:
            raise ValueError(f"unknown no-plan reason {reason!r}")
        self.reason = reason
        super().__init__(message)
