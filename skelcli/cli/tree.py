"""`skelcli tree`: the click command over the library."""

from __future__ import annotations

import click

from ..clikit import (
    CONTEXT,
    index_or_name,
    open_asset,
    outside_option,
    scene_option,
    skin_option,
)


@click.command(context_settings=CONTEXT)
@click.argument("model", type=click.Path(dir_okay=False))
@skin_option
@scene_option
@click.option("--animation", "-a", metavar="A", help="Mark joints by what this clip drives.")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable JSON.")
@click.option("-o", "--output", default="-", metavar="OUT", help="Output file ('-': stdout).")
@outside_option
def tree(model, skin, scene, animation, as_json, output, allow_outside):
    """Print the joint hierarchy of every skin (or of the scene) as a tree.

    Each line: name, flat (depth-sorted) index, glTF node index; non-joint nodes
    between joints are marked. With --animation, joints are marked revolute
    (rotation), prismatic (translation), revolute+prismatic, or +scale.

    \b
    Examples:
      skelcli tree Fox.gltf
      skelcli tree Fox.gltf --animation Walk
      skelcli tree scene.glb --scene --json
    """
    from ..commands.tree.render import tree_json_text, tree_text
    from ..commands.tree.report import tree_report
    from ..output.atomic import atomic_output

    if skin is not None and scene:
        raise click.UsageError("--skin and --scene exclude each other")
    report = tree_report(
        open_asset(model, allow_outside), index_or_name(skin), scene, index_or_name(animation)
    )
    with atomic_output(output, protect=(model,)) as out:
        if as_json:
            out.write(tree_json_text(report) + "\n")
        else:
            tree_text(report, out)
