"""`skelcli render`: the click command over the library."""

from __future__ import annotations

import click

from ..clikit import (
    CONTEXT,
    outside_option,
    posed,
    scene_option,
    skin_option,
    time_option,
)


@click.command(context_settings=CONTEXT)
@click.argument("model", required=False, type=click.Path(dir_okay=False))
@skin_option
@scene_option
@click.option(
    "--pose", "pose_path", metavar="POSE", type=click.Path(dir_okay=False), help="Pose JSON file."
)
@click.option("--animation", "-a", metavar="A", help="Animation index or name.")
@time_option
@click.option(
    "--fps",
    type=click.FloatRange(min=0, min_open=True, max=1e6),
    metavar="F",
    help="A contact sheet: every 1/F s of the clip, both ends included.",
)
@click.option(
    "--view",
    type=click.Choice(["front", "back", "left", "right", "top", "iso"]),
    default="front",
    show_default=True,
    help="Orthographic view (+Y up, +Z front; iso: a fixed oblique view).",
)
@click.option(
    "--axes/--no-axes", default=True, show_default=True, help="Local x/y/z axes (red/green/blue)."
)
@click.option("--labels/--no-labels", default=True, show_default=True, help="Joint names.")
@click.option("--bind", is_flag=True, help="Overlay the bind pose (each joint at inverse(IBM)).")
@click.option(
    "--lint/--no-lint",
    default=True,
    show_default=True,
    help="Highlight joints flagged by `skelcli check`, with a legend of rule codes.",
)
@click.option("-o", "--output", default="-", metavar="OUT.svg", help="Output file ('-': stdout).")
@outside_option
def render(
    model,
    skin,
    scene,
    pose_path,
    animation,
    times,
    fps,
    view,
    axes,
    labels,
    bind,
    lint,
    output,
    allow_outside,
):
    """Draw the skeleton as an SVG picture: bones, joints, local axes, names.

    Several times (--time a,b,c or --fps) give a contact sheet, one small frame per time.

    \b
    Examples:
      skelcli render Fox.gltf -o fox.svg
      skelcli render Fox.gltf --bind --view iso -o fox-bind.svg
      skelcli render Fox.gltf -a Walk --fps 4 --no-labels -o walk.svg
      skelcli render --pose pose.json -o - | rsvg-convert > pose.png
    """
    from ..commands.render import MAX_FRAMES, run_render
    from ..output.atomic import atomic_output

    p = posed(
        model, pose_path, skin, scene, animation, times, fps, allow_outside, max_frames=MAX_FRAMES
    )
    findings = None
    if lint:
        from ..commands.check import lint_file

        findings = lint_file(p.asset.path)
    text = run_render(
        p.asset,
        p.skeleton,
        clip=p.clip,
        times=p.times,
        pose=p.pose,
        view=view,
        axes=axes,
        labels=labels,
        bind=bind,
        findings=findings,
    )
    with atomic_output(output, protect=p.protect) as out:
        out.write(text)
