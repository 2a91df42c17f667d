"""`check --format html`: one self-contained page for CI artifacts.

A summary at the top, then per file: the skeleton picture(s) with flagged joints circled
(inline SVG from skelcli.render), the clip player of `skelcli motion --html` for a file with
clips, and the findings table. No network; one inline script, for the players.
"""

from __future__ import annotations

import html
import os
from typing import IO

from ....output.svgtext import FONT_FAMILY
from .results import hidden_text, summary

MAX_PICTURES = 4  # skins drawn per file
STYLE = (
    """body{font-family:FONTS;margin:1.5em;color:#222}
table{border-collapse:collapse;margin:.5em 0 1.5em}th,td{border:1px solid #ccc;padding:3px 8px;text-align:left;
vertical-align:top;font-size:13px}th{background:#f0f0f0}.error{color:#c00000}.warning{color:#b06000}
.info{color:#007090}.pictures svg{border:1px solid #ddd;margin:0 8px 8px 0;max-width:100%;height:auto}
.summary td{font-weight:bold}code{font-size:12px}.clean{color:#207020}"""
).replace("FONTS", FONT_FAMILY)


def _e(s) -> str:
    return html.escape(str(s), quote=True)


def render_html(results, out: IO[str], fail_on: str = "error", colour: bool = False) -> None:
    s = summary(results)
    out.write(
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        "<title>skelcli check report</title>\n"
    )
    from ...motion.player import PLAYER_JS
    from ...motion.player import STYLE as PLAYER_STYLE

    out.write(
        f"<style>{STYLE}\n{PLAYER_STYLE}</style>\n</head>\n<body>\n<h1>skelcli check report</h1>\n"
    )
    out.write(
        '<table class="summary"><tr><th>files</th><th>errors</th><th>warnings</th><th>infos</th>'
        f'<th>fail on</th></tr>\n<tr><td>{s["files"]}</td><td class="error">{s["errors"]}</td>'
        f'<td class="warning">{s["warnings"]}</td><td class="info">{s["infos"]}</td>'
        f"<td>{_e(fail_on)}</td></tr></table>\n"
    )
    if hidden_text(s):
        out.write(f'<p class="hidden">{_e(hidden_text(s))}.</p>\n')
    out.write('<ul class="files">\n')
    for k, r in enumerate(results):
        n = len(r.findings)
        out.write(
            f'<li><a href="#file{k}">{_e(r.file)}</a>: {n} finding{"s" if n != 1 else ""}</li>\n'
        )
    out.write("</ul>\n")
    players = sum(_file(out, k, r) for k, r in enumerate(results))
    if players:
        out.write(f"<script>{PLAYER_JS}</script>\n")
    out.write("</body>\n</html>\n")


def _file(out, k: int, r) -> bool:
    """One file's section; True when it holds a clip player."""
    out.write(
        f'<section class="file" id="file{k}">\n<h2>{_e(r.file)}</h2>\n<div class="pictures">\n'
    )
    names: dict[str, str] = {}
    try:
        pics, names = _pictures(r)
        for p in pics:
            out.write(p)
    except Exception as e:  # a file the loader refuses still gets its findings table
        out.write(f'<p class="no-picture">no picture: {_e(e)}</p>\n')
    out.write("</div>\n")
    player = _player(r)
    if player:
        out.write(f"<h3>clips</h3>\n{player}")
    if not r.findings:
        out.write('<p class="clean">No findings.</p>\n</section>\n')
        return bool(player)
    out.write(
        '<table class="findings"><tr><th>rule</th><th>severity</th><th>joint</th><th>what (size)</th>'
        "<th>pointer</th></tr>\n"
    )
    for f in r.findings:
        out.write(
            f'<tr><td><code>{_e(f.code)}</code> {_e(f.name)}</td><td class="{_e(f.severity)}">'
            f"{_e(f.severity)}</td><td>{_e(names.get(f.pointer, ''))}</td><td>{_e(f.message)}</td>"
            f"<td><code>{_e(f.pointer)}</code></td></tr>\n"
        )
    out.write("</table>\n</section>\n")
    return bool(player)


PLAYER_FPS = 30.0  # the report's players: half `skelcli motion`'s rate, pages stay small


def _player(r) -> str:
    """The clip player of a file with clips ('' without clips, or when it cannot be read)."""
    try:
        import skelcli

        from ...motion.player import player_section
        from ...motion.report import motion_report

        asset = skelcli.load(r.file)
        if not asset.clips:
            return ""
        return player_section(motion_report(asset, fps=PLAYER_FPS, keep_positions=True))
    except Exception:  # the findings say why a file cannot be read; the page goes on
        return ""


def _pictures(r) -> tuple[list[str], dict[str, str]]:
    """Inline SVG pictures of the file's skins (or scene), and a joint name per pointer."""
    import numpy as np

    import skelcli

    from ....model.pointers import pointer_nodes
    from ... import render

    asset = skelcli.load(r.file)
    skins = asset.doc.json.get("skins")
    nskins = len(skins) if isinstance(skins, list) else 0
    sks = [asset.skeleton(s) for s in range(min(nskins, MAX_PICTURES))] or [asset.scene_hierarchy()]
    pics, names = [], {}
    for sk in sks:
        label = f"{os.path.basename(r.file)}: {render.hierarchy_label(sk)}"
        pic = render.picture(asset, sk, bind=sk.kind == "skin", findings=r.findings, label=label)
        pics.append(render.svg(pic, declaration=False, cell=480.0))
        nodes = np.asarray(sk.nodes).tolist()
        joints = sk.skin_joints() if sk.kind == "skin" else []
        for f in r.findings:
            hit = pointer_nodes(f.pointer.split("/")[1:], asset.reader, sk.skin, joints)
            for n in hit:
                if n in nodes and f.pointer not in names:
                    names[f.pointer] = sk.names[nodes.index(n)] or f"node {n}"
    if nskins > MAX_PICTURES:
        pics.append(
            f'<p class="more">{nskins - MAX_PICTURES} more skins not drawn '
            f"(skelcli render {_e(os.path.basename(r.file))} --skin S)</p>\n"
        )
    return pics, names
