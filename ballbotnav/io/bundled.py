"""The scenarios bundled with ballbotnav: ``maps/NAME.yaml``, with its policy placement
``maps/NAME-policies.yaml`` where one is bundled (map-only scenarios are for ``ballbotnav
place``).

They are found through :func:`ballbotnav.io.files.data_path`, inside the installed package
or at the top of a source checkout, so the library loads them from any working directory::

    from ballbotnav import load_scenario
    from ballbotnav.io.bundled import bundled_scenario

    scenario = load_scenario(*bundled_scenario("paper").paths)
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from ballbotnav.errors import InputError
from ballbotnav.io.files import data_path
from ballbotnav.io.parsing import parse_yaml

__all__ = ["BundledScenario", "bundled_scenario", "bundled_scenarios"]

_POLICIES_SUFFIX = "-policies.yaml"
_SENTENCE = re.compile(r"(.+?(?<!Sec)(?<!Fig)(?<!Eq)(?<!e\.g)(?<!i\.e)[.!?])(\s|$)")
"""A first sentence: up to the first full stop that does not end an abbreviation."""


@dataclass(frozen=True)
class BundledScenario:
    """A bundled map and its policy placement (None for a map-only scenario), with the first
    sentence of the map's header."""

    name: str
    map_path: Path
    policies_path: Path | None
    description: str

    @property
    def paths(self) -> tuple[Path, Path]:
        """``(map, policies)``, the arguments of :func:`~ballbotnav.io.scenario.load_scenario`.

        Raises
        ------
        InputError
            For a map-only scenario (place policies on it first).
        """
        if self.policies_path is None:
            message = "a map-only scenario: place policies on it first (ballbotnav place)"
            raise InputError.single(self.name, "", message)
        return self.map_path, self.policies_path

    @property
    def files(self) -> tuple[Path, ...]:
        """The scenario's bundled files: the map, the files it draws on (an occupancy grid's
        YAML and image) and the policy file where there is one."""
        policies = () if self.policies_path is None else (self.policies_path,)
        return (self.map_path, *_references(self.map_path), *policies)


def _references(map_path: Path) -> tuple[Path, ...]:
    """The files a bundled map reads besides itself: the map_server YAML its ``occupancy``
    names and that YAML's image (none for a polygon map)."""
    doc = parse_yaml(map_path.read_text(encoding="utf-8"), str(map_path))
    section = doc.get("occupancy") if isinstance(doc, dict) else None
    if not isinstance(section, dict) or "map" not in section:
        return ()
    grid = map_path.parent / section["map"]
    image = parse_yaml(grid.read_text(encoding="utf-8"), str(grid))["image"]
    return grid, grid.parent / image


def _description(path: Path) -> str:
    """The first sentence of the file's leading comment block (empty without one)."""
    lines = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        text = line.lstrip("#").strip()
        if not text:
            break
        lines.append(text)
    header = " ".join(lines)
    match = _SENTENCE.match(header)
    return match.group(1) if match else header


def bundled_scenarios() -> list[BundledScenario]:
    """Every bundled scenario, by name."""
    directory = data_path("maps")
    scenarios = []
    for world in sorted(directory.glob("*.yaml")):
        if world.name.endswith(_POLICIES_SUFFIX):
            continue
        policies = directory / f"{world.stem}{_POLICIES_SUFFIX}"
        found = policies if policies.is_file() else None
        scenarios.append(BundledScenario(world.stem, world, found, _description(world)))
    return scenarios


def bundled_scenario(name: str) -> BundledScenario:
    """The bundled scenario ``name`` (e.g. ``"paper"``, ``"moving"``, ``"doorway"``).

    Raises
    ------
    InputError
        When there is no bundled scenario of that name (the message lists them).
    """
    scenarios = {s.name: s for s in bundled_scenarios()}
    if name not in scenarios:
        known = ", ".join(scenarios)
        raise InputError.single(name, "", f"no bundled scenario of that name (there are {known})")
    return scenarios[name]
