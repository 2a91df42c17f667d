"""`skelcli tree`: the click command over the library."""

from __future__ import annotations

import click

from ..clikit import (
    CONTEXT,
    each,
    index_or_name,
    model_files,
    models_argument,
    open_asset,
    outside_option,
    scene_option,
    skin_option,
)
from ..errors import printable


@click.command(context_settings=CONTEXT)
@models_argument()
@skin_option
@scene_option
@click.option("--animation", "-a", metavar="A", help="Mark joints by what this clip drives.")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable JSON.")
@click.option("-o", "--output", default="-", metavar="OUT", help="Output file ('-': stdout).")
@outside_option
def tree(models, skin, scene, animation, as_json, output, allow_outside):
    """Print the joint hierarchy of every skin (or of the scene) as a tree.

    Each line: name, flat (depth-sorted) index, glTF node index; non-joint nodes
    between joints are marked. With --animation, joints are marked revolute
    (rotation), prismatic (translation), revolute+prismatic, or +scale.
    MODEL...: files, folders or glob patterns; several give a header per file
    (--json: a list of documents).

    \b
    Examples:
      skelcli tree Fox.gltf
      skelcli tree Fox.gltf --animation Walk
      skelcli tree scene.glb --scene --json
      skelcli tree "characters/*.glb"
    """
    from ..commands.tree.render import tree_json_text, tree_text
    from ..commands.tree.report import tree_report
    from ..output.atomic import atomic_output
    from ..output.report import wrote

    if skin is not None and scene:
        raise click.UsageError("--skin and --scene exclude each other")
    files, several = model_files(models)
    docs: list[str] = []
    with atomic_output(output, protect=tuple(files)) as out:

        def one(model: str) -> None:
            report = tree_report(
                open_asset(model, allow_outside),
                index_or_name(skin),
                scene,
                index_or_name(animation),
            )
            if as_json:
                docs.append(tree_json_text(report))
                return
            if several:
                out.write(f"{chr(10) if docs else ''}{printable(model)}:\n")
                docs.append(model)
            tree_text(report, out)

        code = each(files, one, several)
        if as_json:
            out.write((f"[{', '.join(docs)}]" if several else "".join(docs)) + "\n")
    wrote(output)
    click.get_current_context().exit(code)
