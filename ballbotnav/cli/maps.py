"""``ballbotnav maps [--copy DIR]``: the bundled scenarios, listed or copied for editing."""

from __future__ import annotations

from pathlib import Path

import click

from ballbotnav.cli.options import quiet_option

__all__ = ["maps_command"]


@click.command("maps")
@click.option(
    "--copy",
    "destination",
    metavar="DIR",
    default=None,
    help="Copy every bundled map, policy and grid file into DIR (created if needed).",
)
@click.option("--force", is_flag=True, help="With --copy, overwrite files already in DIR.")
@quiet_option
def maps_command(destination: str | None, force: bool, quiet: bool) -> None:
    """List the bundled scenarios, or copy them to a directory for editing.

    Each scenario is a map NAME.yaml, with its policy placement NAME-policies.yaml where
    one is bundled; the listing gives the paths to pass as MAP and POLICIES (a map-only
    scenario is for `ballbotnav place MAP`). --copy DIR writes them all to DIR
    (no file is overwritten without --force, and either all are copied or none is).

    Example:

    \b
        ballbotnav maps --copy my-maps
        ballbotnav simulate my-maps/moving.yaml my-maps/moving-policies.yaml
    """
    from ballbotnav.errors import InputError
    from ballbotnav.io.bundled import bundled_scenarios
    from ballbotnav.io.files import data_path
    from ballbotnav.io.outputs import OutputSet, check_output_dir

    scenarios = bundled_scenarios()
    if destination is None and quiet:
        return
    if destination is None:
        width = max(len(s.name) for s in scenarios)
        for s in scenarios:
            click.echo(f"{s.name:<{width}}  {s.description}")
            policies = s.policies_path or "(no policy file)"
            click.echo(f"{'':<{width}}  {s.map_path} {policies}")
        return
    directory = check_output_dir(destination)
    # Each file keeps its place under maps/ (an occupancy grid's grids/NAME.yaml and image),
    # so that the copied scenarios find what they name; a grid two maps share is copied once.
    top = data_path("maps")
    files = {p.relative_to(top).as_posix(): p for s in scenarios for p in s.files}
    folders = {directory / f for name in files for f in Path(name).parents[:-1]}
    blocked = sorted(str(f) for f in folders if f.exists() and not f.is_dir())
    if blocked:
        message = f"cannot copy into {', '.join(blocked)}: not a directory"
        raise InputError.single(destination, "", message)
    existing = [str(directory / name) for name in files if (directory / name).exists()]
    if existing and not force:
        raise InputError.single(
            destination, "", f"would overwrite {', '.join(existing)} (use --force)"
        )
    with OutputSet(directory) as out:
        for name, path in files.items():
            out.write(name, path.read_bytes())
    if not quiet:
        click.echo(f"copied {len(scenarios)} scenarios ({len(files)} files) to {directory}/")
