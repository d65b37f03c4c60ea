"""What a placement placed and measured: the header of the policy file it writes and the
summary ``ballbotnav place`` prints."""

from __future__ import annotations

from dataclasses import dataclass

from ballbotnav.execution.convergence import ConvergenceCheck
from ballbotnav.execution.verification import Verification
from ballbotnav.planning.routes import Passage

__all__ = ["LibraryReport", "PlacementReport"]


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
    routes_tried : int
        Routes tried before this one fitted (1: the first did).
    flows, stops : int
        Policies of each type (the goal's stop policy included).
    narrowest : Passage
        The route's binding passage (:func:`~ballbotnav.planning.routes.binding_passage`).
    scales : tuple of float
        Smallest and largest shape scale k placed (1 = the paper shape).
    speeds : tuple of float
        Smallest and largest exit speed of the flow policies [m/s].
    nominal_time : float
        The route at the placed policies' exit speeds [s].
    min_clearance : float or None
        Smallest gap between a grown outer footprint and an obstacle or wall [m].
    verification : Verification or None
        The check of the placed policies and of the whole navigation (None: not verified).
    rounds : int
        Verification rounds run (each replaced the failed policies by smaller ones).
    """

    map_name: str
    robot_radius: float
    route_length: float
    routes_tried: int
    flows: int
    stops: int
    narrowest: Passage
    scales: tuple[float, float]
    speeds: tuple[float, float]
    nominal_time: float
    min_clearance: float | None
    verification: Verification | None
    rounds: int

    @property
    def count(self) -> int:
        """Policies placed."""
        return self.flows + self.stops

    @property
    def worst(self) -> ConvergenceCheck | None:
        """The policy check with the lowest rate (None when not verified)."""
        return None if self.verification is None else self.verification.worst


@dataclass(frozen=True)
class LibraryReport:
    """What a library placement placed and measured (the header of its file).

    Attributes
    ----------
    map_name : str
    robot_radius : float
        [m].
    stations : int
        Rest points (junctions and dead ends of the medial axis).
    ways : int
        Directed ways between stations tried (two per corridor).
    placed : int
        Directed ways whose chain was placed (and verified, when checked).
    left_out : tuple of str
        Each directed way left out, and why.
    flows, stops : int
        Policies of each type.
    length : float
        The ways placed, summed [m].
    min_clearance : float or None
        Smallest gap between a grown outer footprint and an obstacle or wall [m].
    connected : int
        Stations from which every other station can be reached through the prepares graph
        (at most ``stations``).
    verification : Verification or None
        The check of every policy (None: not verified).
    rounds : int
        Verification rounds run.
    """

    map_name: str
    robot_radius: float
    stations: int
    ways: int
    placed: int
    left_out: tuple[str, ...]
    flows: int
    stops: int
    length: float
    min_clearance: float | None
    connected: int
    verification: Verification | None
    rounds: int

    @property
    def count(self) -> int:
        """Policies placed."""
        return self.flows + self.stops
