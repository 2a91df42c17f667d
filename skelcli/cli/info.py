"""`skelcli info`: the click command over the library."""

from __future__ import annotations

import click

from ..clikit import (
    CONTEXT,
    each,
    model_files,
    models_argument,
    open_asset,
    outside_option,
)
from ..errors import plural


@click.command(context_settings=CONTEXT)
@models_argument()
@click.option("--json", "as_json", is_flag=True, help="Machine-readable JSON.")
@click.option("-o", "--output", default="-", metavar="OUT", help="Output file ('-': stdout).")
@outside_option
def info(models, as_json, output, allow_outside):
    """Summarise a file: skins, animations, meshes, extensions.

    Several files, a folder or a glob: one inventory table of the asset library instead (file,
    skins, joints, clips, humanoid coverage, size), a line of totals under it.

    \b
    Examples:
      skelcli info Fox.gltf
      skelcli info Fox.gltf --json | jq '.skins[0].joints'
      skelcli info assets/
      skelcli info "assets/**/*.glb" --json | jq '.totals'
    """
    from ..commands.info import (
        info_json,
        info_table,
        inventory_json,
        inventory_row,
        inventory_table,
        summarize,
    )
    from ..output.atomic import atomic_output
    from ..output.report import wrote

    files, several = model_files(models)
    if not several:
        model = files[0]
        asset = open_asset(model, allow_outside)
        report = summarize(asset, model)
        protect = (model, *map(str, getattr(asset, "input_files", ())))
        with atomic_output(output, protect=protect) as out:
            out.write(info_json(report) if as_json else info_table(report))
        wrote(output)
        return
    rows: list[dict] = []
    code = each(files, lambda f: rows.append(inventory_row(open_asset(f, allow_outside), f)))
    with atomic_output(output, protect=tuple(files)) as out:
        out.write(inventory_json(rows) if as_json else inventory_table(rows))
    wrote(output, plural(len(rows), "file"))
    click.get_current_context().exit(code)
