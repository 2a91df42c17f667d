"""`skelcli info`: the click command over the library."""

from __future__ import annotations

import click

from ..clikit import (
    CONTEXT,
    open_asset,
    outside_option,
)


@click.command(context_settings=CONTEXT)
@click.argument("model", type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Machine-readable JSON.")
@click.option("-o", "--output", default="-", metavar="OUT", help="Output file ('-': stdout).")
@outside_option
def info(model, as_json, output, allow_outside):
    """Summarise a file: skins, animations, meshes, extensions.

    \b
    Examples:
      skelcli info Fox.gltf
      skelcli info Fox.gltf --json | jq '.skins[0].joints'
    """
    from ..commands.info import info_json, info_table, summarize
    from ..output.atomic import atomic_output

    asset = open_asset(model, allow_outside)
    report = summarize(asset, model)
    protect = (model, *map(str, getattr(asset, "input_files", ())))
    with atomic_output(output, protect=protect) as out:
        out.write(info_json(report) if as_json else info_table(report))
