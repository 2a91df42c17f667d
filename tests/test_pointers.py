"""model.pointers: the glTF nodes a finding's JSON pointer names, on a hand-made clip."""

from __future__ import annotations

import json

import pytest
from conftest import GEN

import skelcli
from skelcli.model.pointers import pointer_nodes


@pytest.fixture(scope="module")
def reader(tmp_path_factory):
    """chain.gltf (Root 0 → Mid 1 → Tip 2, skin joints [0, 1, 2]; Wave: channel k drives node
    k from sampler k) plus a fourth channel: sampler 0 also drives Tip's rotation."""
    doc = json.loads((GEN / "chain.gltf").read_text())
    doc["animations"][0]["channels"].append(
        {"sampler": 0, "target": {"node": 2, "path": "rotation"}}
    )
    p = tmp_path_factory.mktemp("ptr") / "chain.gltf"
    p.write_text(json.dumps(doc))
    return skelcli.load(p).reader


@pytest.mark.parametrize(
    "pointer,nodes",
    [
        ("/nodes/3", [3]),
        ("/nodes/1/rotation/2", [1]),
        ("/skins/0/joints/2", [2]),
        ("/skins/0/joints/3", []),  # past the joint list
        ("/skins/1/joints/0", []),  # another skin
        ("/skins/0", []),  # the skin itself: no one node
        ("/animations/0/channels/1", [1]),
        ("/animations/0/channels/3/target", [2]),
        ("/animations/0/samplers/0", [0, 2]),  # every node its sampler drives, sorted
        ("/animations/0/samplers/2/output", [2]),
        ("/animations/0/samplers/9", []),
        ("/animations/1/channels/0", []),  # no such clip
        ("/animations/0/extras/0", []),
        ("/accessors/3", []),
        ("/nodes/x", []),
        ("", []),
    ],
)
def test_pointer_nodes(reader, pointer, nodes):
    parts = pointer.split("/")[1:]
    assert pointer_nodes(parts, reader, 0, [0, 1, 2]) == nodes
