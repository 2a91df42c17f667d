"""`skelcli motion`: the click command over the library."""

from __future__ import annotations

import click

from ..clikit import CONTEXT, index_or_name, map_option, open_asset, outside_option


@click.command(context_settings=CONTEXT)
@click.argument("model", type=click.Path(dir_okay=False))
@click.option(
    "--animation",
    "-a",
    "animations",
    multiple=True,
    metavar="CLIP",
    help="Animation index or name; repeatable (default: every clip).",
)
@map_option
@click.option(
    "--fps",
    type=click.FloatRange(min=0, min_open=True, max=1e5),
    default=60.0,
    show_default=True,
    metavar="F",
    help="Sample every 1/F s over the clip's keys, both ends included.",
)
@click.option("--json", "as_json", is_flag=True, help="Machine-readable JSON.")
@click.option(
    "--plot",
    metavar="OUT.svg",
    type=click.Path(dir_okay=False),
    help="Write an SVG: feet heights and speeds over time, contact/skate bars, the hips' path.",
)
@click.option(
    "--html",
    metavar="OUT.html",
    type=click.Path(dir_okay=False),
    help="Write a self-contained page that plays each clip beside its numbers.",
)
@click.option(
    "--config",
    "config",
    metavar="FILE",
    type=click.Path(dir_okay=False),
    help="Clip contracts from FILE (default: [tool.skelcli.clips] of the nearest pyproject.toml).",
)
@click.option("-o", "--output", default="-", metavar="OUT", help="Output file ('-': stdout).")
@outside_option
def motion(model, animations, map_file, fps, as_json, plot, html, config, output, allow_outside):
    """Is the motion any good? Loop seam, root travel, foot contact and skating,
    floor penetration, bone stretch and jitter of each clip.

    Lengths are fractions of H, the rest height (head above the lowest foot
    joint), speeds in H/s; metres too where the file is in metres. The feet
    come from the humanoid map (the file's, else automatic; --map), else the
    rig's lowest joints. Contracts (loop, in-place, speed) come from
    [tool.skelcli.clips] or --config.

    \b
    Examples:
      skelcli motion Fox.gltf
      skelcli motion Soldier.glb -a Walk -a Run --json
      skelcli motion clip.vrma --fps 120
      skelcli motion Fox.gltf --plot fox.svg --html fox.html
      skelcli motion hero.glb --config clips.toml
    """
    from ..commands.check.config import load_settings
    from ..commands.motion.render import motion_json, motion_text
    from ..commands.motion.report import motion_report
    from ..output.atomic import atomic_output

    settings = load_settings(config)
    asset = open_asset(model, allow_outside)
    report = motion_report(
        asset,
        animations=[v for a in animations if (v := index_or_name(a)) is not None] or None,
        map_file=map_file,
        fps=fps,
        contracts=settings.clips,
        keep_positions=html is not None,
    )
    protect = (model, *(p for p in (map_file, config) if p), *map(str, asset.input_files))
    if plot is not None:
        from ..commands.motion.plot import motion_svg

        with atomic_output(plot, protect=protect) as out:
            out.write(motion_svg(report))
    if html is not None:
        from ..commands.motion.player import motion_html

        with atomic_output(html, protect=protect) as out:
            out.write(motion_html(report))
    if (plot is None and html is None) or as_json or output != "-":
        with atomic_output(output, protect=protect) as out:
            out.write(motion_json(report) if as_json else motion_text(report))
