"""How a Monte Carlo check draws and judges: the per-policy check's settings
(:class:`CheckSettings`, ``check-domains``' options and their defaults, which ``place`` uses
too) and the end-to-end check's target.

Apart from the checks themselves (:mod:`ballbotnav.execution.convergence`,
:mod:`ballbotnav.execution.sequence_check`) so that what only names the settings (a cache key,
the command line) loads no simulator: a library query whose links are all cached places and
checks nothing.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ballbotnav.execution.statistics import SequentialRule

__all__ = ["DEFAULT_CHECK", "DEFAULT_LEAN", "DEFAULT_TARGET", "CheckSettings"]

DEFAULT_TARGET = 0.9
"""Probability of reaching the goal that ``verified`` stands for (``--sequence-target``)."""

DEFAULT_LEAN = (0.75, 1.25)
"""Default half-widths of the sampled lean [deg] and lean rate [deg/s], per axis: what robots
meet when they enter a policy, measured (``tools/entry_lean.py``) at the 907 activations of
placed runs on the paper, doorway, corridor, uturn and office maps, unpushed and with a random
10-40 N push in each of ten runs a map. Unpushed, the largest lean met was 0.64 deg and the
largest rate 0.63 deg/s; with pushes, 99 % of the entries lean at most 0.64 deg and turn at
most 1.13 deg/s. The box covers those with a little to spare; the 1 % beyond (just after a
push, up to 3.9 deg and 4.2 deg/s) is the replanning's to handle, and the end-to-end check
(:mod:`ballbotnav.execution.sequence_check`) measures it."""


@dataclass(frozen=True)
class CheckSettings:
    """How the per-policy Monte Carlo check draws and judges (``check-domains``' options and
    their defaults, which ``place`` uses too).

    Attributes
    ----------
    samples : int or None
        Samples per policy; None: ``--samples auto``, the sequential rule up to
        ``max_samples``.
    max_samples, seed, confidence, min_rate
        As :func:`verify_domains` takes them.
    lean : (deg, deg/s) or None
        Half-widths of the entry lean box; None: upright.
    """

    samples: int | None = None
    max_samples: int = 2000
    seed: int = 0
    confidence: float = 0.95
    min_rate: float = 0.95
    lean: tuple[float, float] | None = DEFAULT_LEAN

    @property
    def rule(self) -> SequentialRule:
        """The stopping rule these settings stand for."""
        from ballbotnav.execution.statistics import SequentialRule

        if self.samples is None:
            return SequentialRule(self.confidence, self.min_rate, self.max_samples)
        return SequentialRule.fixed(self.samples, self.confidence, self.min_rate)

    def kwargs(self) -> dict[str, Any]:
        """The settings as :func:`verify_domains`' keywords."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def to_document(self) -> dict[str, Any]:
        """The ``sampling`` entry of ``check.json``."""
        return {
            "samples": "auto" if self.samples is None else self.samples,
            "max_samples": self.max_samples if self.samples is None else self.samples,
            "seed": self.seed,
            "confidence": self.confidence,
            "level": self.rule.level,
            "looks": list(self.rule.schedule),
            "min_rate": self.min_rate,
            "lean": None
            if self.lean is None
            else {"lean_deg": self.lean[0], "lean_rate_deg_s": self.lean[1]},
        }

    def describe(self) -> str:
        """The settings in a line."""
        if self.samples is None:
            how = (
                f"--samples auto: looks at {', '.join(map(str, self.rule.schedule))} samples, "
                f"bounds at {self.rule.level:.4f} per look for {self.confidence:g} overall"
            )
        else:
            how = f"{self.samples} samples per policy, bounds at confidence {self.confidence:g}"
        shape = (
            "upright"
            if self.lean is None
            else f"lean uniform in ±{self.lean[0]:g}° and ±{self.lean[1]:g}°/s per axis"
        )
        return (
            f"Monte Carlo: {how}; {shape}; seed {self.seed}; verified: lower >= {self.min_rate:g}"
        )


DEFAULT_CHECK = CheckSettings()
"""How placed policies are checked by default: as ``check-domains --samples auto``."""
