"""`skelcli humanoid`: the click command over the library."""

from __future__ import annotations

import sys

import click

from ..clikit import (
    CONTEXT,
    index_or_name,
    map_option,
    open_asset,
    outside_option,
    skin_option,
)


@click.command(context_settings=CONTEXT)
@click.argument("model", type=click.Path(dir_okay=False))
@skin_option
@map_option
@click.option("--auto", is_flag=True, help="An automatic map even where the file has its own.")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable JSON (what --map reads).")
@click.option("-o", "--output", default="-", metavar="OUT", help="Output file ('-': stdout); JSON.")
@outside_option
def humanoid(model, skin, map_file, auto, as_json, output, allow_outside):
    """Which node is each VRM humanoid bone: the file's map (VRM 1.0, VRM 0.x, VRMA), else automatic.

    \b
    Examples:
      skelcli humanoid avatar.vrm
      skelcli humanoid rig.glb --json -o rig-map.json
      skelcli humanoid rig.glb --map fixed-map.json
    """
    from ..commands.humanoid import humanoid_json, humanoid_report, humanoid_table
    from ..output.atomic import atomic_output

    asset = open_asset(model, allow_outside)
    report = humanoid_report(asset, model, skin=index_or_name(skin), map_file=map_file, auto=auto)
    with atomic_output(output, protect=(model, *(p for p in (map_file,) if p))) as out:
        out.write(humanoid_json(report) if as_json or output != "-" else humanoid_table(report))
    if report.not_humanoid:  # a quadruped named like a humanoid: said, and exit 1
        sys.exit(1)
