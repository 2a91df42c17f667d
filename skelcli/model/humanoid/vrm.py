"""Read the humanoid bone map of a VRM 1.0, VRM 0.x or VRM Animation glTF.

Works on the parsed glTF JSON only and never raises on any JSON shape:
whatever is malformed becomes a :class:`Problem` and is left out of the map.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

from .bones import BONE_NAMES, V0_BONE_NAMES, V0_TO_V1

# Which extension wins when several are present: three-vrm's
# VRMHumanoidLoaderPlugin tries VRMC_vrm (1.0) first, then VRM (0.x); a VRM
# Animation file carries its own map, consulted last.
SOURCES: tuple[str, ...] = ("VRMC_vrm", "VRM", "VRMC_vrm_animation")

# Problem kinds (stable strings, mapped to rule codes by the caller).
UNKNOWN_BONE = "unknown-bone"  # name not a humanoid bone of that version
BAD_NODE = "bad-node"  # node missing, not an integer, out of range
DUPLICATE_BONE = "duplicate-bone"  # 0.x: the same bone listed twice (first wins)
SHARED_NODE = "shared-node"  # two bones on one node
BAD_TYPE = "bad-type"  # a JSON value of the wrong type
MISSING_HUMANOID = "missing-humanoid"  # extension present, no humanoid object
IGNORED_SOURCE = "ignored-source"  # another humanoid extension shadowed
UNDECLARED = "undeclared-extension"  # source not listed in extensionsUsed


class Problem(NamedTuple):
    """One issue: ``kind``, JSON pointer of the offending value, message params."""

    kind: str
    pointer: str
    params: dict[str, Any]


@dataclass
class HumanoidMap:
    """A humanoid bone map as read from the file (names in VRM 1.0 terms)."""

    source: str
    bones: dict[str, int] = field(default_factory=dict)
    pointers: dict[str, str] = field(default_factory=dict)
    problems: list[Problem] = field(default_factory=list)

    @property
    def node_bones(self) -> dict[int, str]:
        """node index -> first bone mapped on it."""
        out: dict[int, str] = {}
        for b, n in self.bones.items():
            out.setdefault(n, b)
        return out


def escape(token: str) -> str:
    """Escape one JSON-pointer reference token (RFC 6901)."""
    return token.replace("~", "~0").replace("/", "~1")


def _type_name(v: Any) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "boolean"
    if isinstance(v, (int, float)):
        return "number"
    if isinstance(v, str):
        return "string"
    if isinstance(v, (list, tuple)):
        return "array"
    if isinstance(v, dict):
        return "object"
    return type(v).__name__


def _node_problem(v: Any, count: int, ptr: str) -> Problem | None:
    """A bad-node problem for ``v`` unless it is a node index below ``count``."""
    shown = v if v is None or isinstance(v, (bool, int, float, str)) else _type_name(v)
    # bool is an int subclass in Python but never a JSON integer.
    if isinstance(v, bool) or not isinstance(v, int):
        reason = "missing" if v is None else "not-integer"
        return Problem(BAD_NODE, ptr, {"node": shown, "reason": reason, "count": count})
    if not 0 <= v < count:
        return Problem(BAD_NODE, ptr, {"node": v, "reason": "out-of-range", "count": count})
    return None


def _node_count(gltf: dict) -> int:
    nodes = gltf.get("nodes")
    return len(nodes) if isinstance(nodes, list) else 0


def read_map(gltf: Any) -> HumanoidMap | None:
    """The file's humanoid map, or None when no humanoid extension is present."""
    if not isinstance(gltf, dict):
        return None
    exts = gltf.get("extensions")
    if not isinstance(exts, dict):
        return None
    present = [s for s in SOURCES if s in exts]
    if not present:
        return None
    with_humanoid = [s for s in present if isinstance(exts[s], dict) and "humanoid" in exts[s]]
    source = with_humanoid[0] if with_humanoid else present[0]
    hmap = HumanoidMap(source)
    base = f"/extensions/{source}"
    for other in with_humanoid[1:]:
        hmap.problems.append(
            Problem(
                IGNORED_SOURCE, f"/extensions/{other}/humanoid", {"used": source, "ignored": other}
            )
        )
    used = gltf.get("extensionsUsed")
    if not (isinstance(used, list) and source in used):
        hmap.problems.append(Problem(UNDECLARED, "/extensionsUsed", {"extension": source}))
    ext = exts[source]
    if not isinstance(ext, dict):
        hmap.problems.append(
            Problem(BAD_TYPE, base, {"expected": "object", "found": _type_name(ext)})
        )
        return hmap
    if "humanoid" not in ext:
        hmap.problems.append(Problem(MISSING_HUMANOID, base, {"extension": source}))
        return hmap
    humanoid = ext["humanoid"]
    if not isinstance(humanoid, dict):
        hmap.problems.append(
            Problem(
                BAD_TYPE, base + "/humanoid", {"expected": "object", "found": _type_name(humanoid)}
            )
        )
        return hmap
    ptr = base + "/humanoid/humanBones"
    bones = humanoid.get("humanBones")
    count = _node_count(gltf)
    if source == "VRM":
        _read_v0(bones, ptr, count, hmap)
    else:
        _read_v1(bones, ptr, count, hmap)
    _shared_nodes(hmap)
    return hmap


def _shaped(bones: Any, kind: type, expected: str, ptr: str, hmap: HumanoidMap) -> bool:
    """Whether the humanBones value is a ``kind``; else its problem (missing, or the wrong type)."""
    if isinstance(bones, kind):
        return True
    found = "missing" if bones is None else _type_name(bones)
    hmap.problems.append(Problem(BAD_TYPE, ptr, {"expected": expected, "found": found}))
    return False


def _read_v1(bones: Any, ptr: str, count: int, hmap: HumanoidMap) -> None:
    """1.0 / VRMA shape: ``{boneName: {"node": i}}``."""
    if not _shaped(bones, dict, "object", ptr, hmap):
        return
    known = set(BONE_NAMES)
    for name, entry in bones.items():
        p = f"{ptr}/{escape(str(name))}"
        if name not in known:
            hint = V0_TO_V1.get(name) if name in V0_BONE_NAMES else None
            hmap.problems.append(Problem(UNKNOWN_BONE, p, {"bone": str(name), "hint": hint}))
            continue
        if not isinstance(entry, dict):
            hmap.problems.append(
                Problem(BAD_TYPE, p, {"expected": "object", "found": _type_name(entry)})
            )
            continue
        bad = _node_problem(entry.get("node"), count, p + "/node")
        if bad:
            hmap.problems.append(bad)
            continue
        hmap.bones[name] = entry["node"]
        hmap.pointers[name] = p


def _read_v0(bones: Any, ptr: str, count: int, hmap: HumanoidMap) -> None:
    """0.x shape: ``[{"bone": name, "node": i}, ...]``, names converted to 1.0."""
    if not _shaped(bones, list, "array", ptr, hmap):
        return
    for i, entry in enumerate(bones):
        p = f"{ptr}/{i}"
        if not isinstance(entry, dict):
            hmap.problems.append(
                Problem(BAD_TYPE, p, {"expected": "object", "found": _type_name(entry)})
            )
            continue
        name = entry.get("bone")
        if not isinstance(name, str):
            hmap.problems.append(
                Problem(
                    BAD_TYPE,
                    p + "/bone",
                    {
                        "expected": "string",
                        "found": "missing" if name is None else _type_name(name),
                    },
                )
            )
            continue
        if name not in V0_BONE_NAMES:
            hmap.problems.append(Problem(UNKNOWN_BONE, p + "/bone", {"bone": name, "hint": None}))
            continue
        bone = V0_TO_V1[name]
        if bone in hmap.bones:
            # three-vrm keeps the first entry and warns about the rest.
            hmap.problems.append(
                Problem(DUPLICATE_BONE, p, {"bone": bone, "first": hmap.pointers[bone]})
            )
            continue
        bad = _node_problem(entry.get("node"), count, p + "/node")
        if bad:
            hmap.problems.append(bad)
            continue
        hmap.bones[bone] = entry["node"]
        hmap.pointers[bone] = p


def _shared_nodes(hmap: HumanoidMap) -> None:
    seen: dict[int, str] = {}
    for bone, node in hmap.bones.items():
        if node in seen:
            hmap.problems.append(
                Problem(
                    SHARED_NODE,
                    hmap.pointers[bone],
                    {"node": node, "bone": bone, "other": seen[node]},
                )
            )
        else:
            seen[node] = bone
