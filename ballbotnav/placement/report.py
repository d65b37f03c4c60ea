"""What a placement placed and measured: the header of the policy file it writes and the
summary ``ballbotnav place`` prints."""

from __future__ import annotations

from dataclasses import dataclass

from ballbotnav.placement.verify import Verdict

__all__ = ["PlacementReport"]


@dataclass(frozen=True)
class PlacementReport:
    """What was placed and measured (the header of the written file).

    Attributes
    ----------
    map_name : str
    robot_radius : float
        [m].
    route_length : float
        [m].
    flows, stops : int
        Policies of each type (the goal's stop policy included).
    narrowest_width : float
        Width of the narrowest passage along the route
        (:meth:`~ballbotnav.planning.freespace.FreeSpace.passage_width`) [m].
    narrowest_at : tuple of float
        Where it is (x, y) [m].
    scales : tuple of float
        Smallest and largest shape scale k placed (1 = the paper shape).
    speeds : tuple of float
        Smallest and largest exit speed of the flow policies [m/s].
    min_clearance : float or None
        Smallest gap between a grown outer footprint and a static obstacle [m].
    samples : int
        Monte Carlo samples per policy (0: not verified).
    worst : Verdict or None
        The verdict with the lowest rate.
    verdicts : tuple of Verdict
        Every policy's verdict after the last round (empty when not verified).
    unverified : tuple of str
        Policies that failed their check after the last round.
    rounds : int
        Verification rounds run.
    seed : int
    """

    map_name: str
    robot_radius: float
    route_length: float
    flows: int
    stops: int
    narrowest_width: float
    narrowest_at: tuple[float, float]
    scales: tuple[float, float]
    speeds: tuple[float, float]
    min_clearance: float | None
    samples: int
    worst: Verdict | None
    verdicts: tuple[Verdict, ...]
    unverified: tuple[str, ...]
    rounds: int
    seed: int

    @property
    def count(self) -> int:
        """Policies placed."""
        return self.flows + self.stops

    @property
    def worst_rate(self) -> float | None:
        """The lowest verification rate (None when not verified)."""
        return None if self.worst is None else self.worst.rate
