"""The glTF nodes a JSON pointer into the document names (``/nodes/N``, a skin's joint, an
animation's channel or sampler): how a finding's pointer becomes the joints a picture or a
report marks."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .reader import Reader


def pointer_nodes(
    parts: list[str], reader: Reader, skin: int | None, skin_joints: Sequence[int]
) -> list[int]:
    """The glTF nodes a JSON pointer (its tokens, ``parts``) names: the node itself, a joint of
    skin ``skin`` (``skin_joints``: its joint list), or the nodes an animation's channel or
    sampler drives (channels as the one reader resolved them). [] for anything else."""

    def num(k: int) -> int | None:
        return int(parts[k]) if len(parts) > k and parts[k].isdigit() else None

    first, third = num(1), num(3)
    if parts and parts[0] == "nodes" and first is not None:
        return [first]
    if parts[:1] == ["skins"] and first == skin and len(parts) > 3 and parts[2] == "joints":
        return [int(skin_joints[third])] if third is not None and third < len(skin_joints) else []
    if parts[:1] == ["animations"] and first is not None and third is not None:
        clips = reader.clips
        if first >= len(clips):
            return []
        targets = clips[first].targets
        if parts[2] == "channels":
            return [t.node for t in targets if t.index == third and t.node is not None]
        if parts[2] == "samplers":
            return sorted({t.node for t in targets if t.sampler == third and t.node is not None})
    return []
