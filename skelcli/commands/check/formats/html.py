"""`check --format html`: one self-contained page for CI artifacts.

A summary at the top, then per file: the skeleton picture(s) with flagged joints circled
(inline SVG from skelcli.render), and the findings table. No scripts, no network.
"""

from __future__ import annotations

import html
import os
from typing import IO

from .results import summary

MAX_PICTURES = 4  # skins drawn per file
STYLE = """body{font-family:sans-serif;margin:1.5em;color:#222}
table{border-collapse:collapse;margin:.5em 0 1.5em}th,td{border:1px solid #ccc;padding:3px 8px;text-align:left;
vertical-align:top;font-size:13px}th{background:#f0f0f0}.error{color:#c00000}.warning{color:#b06000}
.info{color:#007090}.pictures svg{border:1px solid #ddd;margin:0 8px 8px 0;max-width:100%;height:auto}
.summary td{font-weight:bold}code{font-size:12px}.clean{color:#207020}"""


def _e(s) -> str:
    return html.escape(str(s), quote=True)


def render_html(results, out: IO[str], fail_on: str = "error", colour: bool = False) -> None:
    s = summary(results)
    out.write(
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        "<title>skelcli check report</title>\n"
    )
    out.write(f"<style>{STYLE}</style>\n</head>\n<body>\n<h1>skelcli check report</h1>\n")
    out.write(
        '<table class="summary"><tr><th>files</th><th>errors</th><th>warnings</th><th>infos</th>'
        f'<th>fail on</th></tr>\n<tr><td>{s["files"]}</td><td class="error">{s["errors"]}</td>'
        f'<td class="warning">{s["warnings"]}</td><td class="info">{s["infos"]}</td>'
        f"<td>{_e(fail_on)}</td></tr></table>\n"
    )
    out.write('<ul class="files">\n')
    for k, r in enumerate(results):
        n = len(r.findings)
        out.write(
            f'<li><a href="#file{k}">{_e(r.file)}</a>: {n} finding{"s" if n != 1 else ""}</li>\n'
        )
    out.write("</ul>\n")
    for k, r in enumerate(results):
        _file(out, k, r)
    out.write("</body>\n</html>\n")


def _file(out, k: int, r) -> None:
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
    if not r.findings:
        out.write('<p class="clean">No findings.</p>\n</section>\n')
        return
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
