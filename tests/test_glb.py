"""The GLB container (glTF 2.0 § 4.4): the one chunk iterator (``skelcli.file.glb``) on
hand-built files, and what each reader and writer of GLB files does with it (the document,
the byte-preserving editor, check's source positions)."""

from __future__ import annotations

import base64
import json
import struct

import pytest
from click.testing import CliRunner
from conftest import FIXTURES

from skelcli.cli import cli
from skelcli.errors import AssetError
from skelcli.file import glb
from skelcli.file.document import Document, pack_glb

JSON, BIN, OTHER = 0x4E4F534A, 0x004E4942, 0x12345678


def chunk(ctype: int, body: bytes, length: int | None = None) -> bytes:
    """A chunk written as told: ``length`` may lie about the body."""
    return struct.pack("<II", len(body) if length is None else length, ctype) + body


def container(*chunks: bytes, version: int = 2, total: int | None = None) -> bytes:
    body = b"".join(chunks)
    return struct.pack("<4sII", b"glTF", version, 12 + len(body) if total is None else total) + body


DOC = b'{"asset":{"version":"2.0"}}'  # 27 bytes: one byte of padding
PADDED = DOC + b" "


def test_chunks_in_file_order_with_offsets_and_padding():
    data = container(chunk(JSON, PADDED), chunk(BIN, b"\1\2\3\0"), chunk(OTHER, b"abcdefgh"))
    got = list(glb.chunks(data))
    assert [(c.type, c.offset, bytes(c.body)) for c in got] == [
        (JSON, 12, PADDED),
        (BIN, 12 + 8 + 28, b"\1\2\3\0"),
        (OTHER, 12 + 8 + 28 + 8 + 4, b"abcdefgh"),
    ]
    assert [c.end for c in got] == [48, 60, 76] and len(data) == 76
    parts = glb.split(data)
    assert bytes(parts.json) == PADDED and json.loads(bytes(parts.json)) == json.loads(DOC)
    assert bytes(parts.bin) == b"\1\2\3\0"  # the padding is the body's: byteLength decides


def test_unknown_chunks_are_skipped_by_readers():
    """Chunks of unknown types are ignored (the spec's rule for clients), wherever they are."""
    data = container(chunk(JSON, PADDED), chunk(OTHER, b"\xff" * 4), chunk(BIN, b"\7" * 8))
    parts = glb.split(data)
    assert bytes(parts.bin) == b"\7" * 8 and [c.type for c in parts.chunks] == [JSON, OTHER, BIN]
    data = container(chunk(JSON, PADDED), chunk(OTHER, b""), chunk(OTHER + 1, b"\0" * 4))
    assert glb.split(data).bin is None


def test_bin_chunk_missing():
    data = container(chunk(JSON, PADDED))
    parts = glb.split(data)
    assert parts.bin is None and len(parts.chunks) == 1


def test_trailing_bytes_after_the_header_length_are_not_chunks():
    data = container(chunk(JSON, PADDED)) + b"junk"
    assert [c.type for c in glb.chunks(data)] == [JSON]


@pytest.mark.parametrize(
    "data,message",
    [
        (b"glTF\2\0\0\0", "GLB header truncated (file shorter than 12 bytes)"),
        (container(chunk(JSON, PADDED), version=1), "unsupported GLB version 1 (expected 2)"),
        (container(chunk(JSON, PADDED), total=52), "GLB header length 52 exceeds the file size 48"),
        (container(chunk(JSON, PADDED), total=46), "GLB length 46 is not a multiple of 4"),
        (container(total=12) + b"\0" * 8, "GLB header length 12 leaves no room for a JSON chunk"),
        (container(chunk(JSON, PADDED), b"\0\0\0\0"), "GLB chunk header at byte 48 truncated"),
        (
            container(chunk(JSON, PADDED, length=32)),
            "GLB chunk at byte 12 claims 32 bytes, only 28 left",
        ),
        (
            container(chunk(JSON, PADDED), chunk(BIN, b"\0" * 8, length=2**32 - 4)),
            "GLB chunk at byte 48 claims 4294967292 bytes, only 8 left",
        ),
        (
            container(chunk(JSON, PADDED, length=27) + b"\0\0\0\0"),
            "GLB chunk at byte 12 length 27 is not a multiple of 4",
        ),
    ],
)
def test_framing_errors(data, message):
    with pytest.raises(AssetError) as e:
        list(glb.chunks(data))
    assert str(e.value) == message


@pytest.mark.parametrize(
    "data,message",
    [
        (
            container(chunk(BIN, b"\0" * 4), chunk(JSON, PADDED)),
            "GLB first chunk is not a JSON chunk",
        ),
        (
            container(chunk(JSON, PADDED), chunk(JSON, PADDED)),
            "GLB has a second JSON chunk at byte 48",
        ),
        (
            container(chunk(JSON, PADDED), chunk(BIN, b""), chunk(BIN, b"\0" * 4)),
            "GLB has a second BIN chunk at byte 56",
        ),
    ],
)
def test_order_errors(data, message):
    assert list(glb.chunks(data))  # framed correctly: only the order is wrong
    with pytest.raises(AssetError) as e:
        glb.split(data)
    assert str(e.value) == message


def test_document_reads_through_the_iterator(tmp_path):
    p = tmp_path / "a.glb"
    p.write_bytes(container(chunk(JSON, PADDED), chunk(OTHER, b"x" * 4), chunk(BIN, b"\5" * 4)))
    doc = Document(p)
    assert doc.json == {"asset": {"version": "2.0"}} and bytes(doc.bin) == b"\5" * 4
    assert doc.raw == p.read_bytes()
    p.write_bytes(container(chunk(JSON, PADDED), chunk(BIN, b"", length=8)))
    r = CliRunner().invoke(cli, ["tree", str(p)])
    assert r.exit_code == 2
    assert r.output == f"skelcli: error: {p}: GLB chunk at byte 48 claims 8 bytes, only 0 left\n"


def test_buffer_without_uri_and_no_bin_chunk(tmp_path):
    doc = {"asset": {"version": "2.0"}, "buffers": [{"byteLength": 4}]}
    p = tmp_path / "a.glb"
    p.write_bytes(pack_glb(doc, b"")[:-8])  # the BIN chunk cut off, the length fixed below
    raw = bytearray(p.read_bytes())
    raw[8:12] = struct.pack("<I", len(raw))
    p.write_bytes(bytes(raw))
    d = Document(p)
    assert d.bin is None
    with pytest.raises(AssetError) as e:
        d.buffer(0)
    assert str(e.value) == f"{p}: /buffers/0: buffer has no uri and there is no GLB BIN chunk"


def test_pack_glb_round_trip():
    doc = {"asset": {"version": "2.0"}, "buffers": [{"byteLength": 5}], "scene": 0}
    data = pack_glb(doc, b"\1\2\3\4\5")
    parts = glb.split(data)
    assert struct.unpack_from("<I", data, 8)[0] == len(data) and len(data) % 4 == 0
    js = json.dumps(doc, separators=(",", ":")).encode()
    assert len(js) % 4 == 2 and bytes(parts.json) == js + b"  "  # padded with spaces
    assert bytes(parts.bin) == b"\1\2\3\4\5\0\0\0"


def test_editor_keeps_unknown_chunks_and_bin_padding(tmp_path):
    """fix re-packs a GLB through the iterator: its edits land in the JSON and BIN chunks, an
    unknown chunk after them comes out byte for byte."""
    src = FIXTURES / "lint" / "SK206.gltf"
    doc = json.loads(src.read_text())
    data = base64.b64decode(doc["buffers"][0].pop("uri").split(",", 1)[1])
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    extra = chunk(OTHER, b"keep me!")
    p = tmp_path / "in.glb"
    p.write_bytes(container(chunk(JSON, js), chunk(BIN, data + b"\0" * (-len(data) % 4)), extra))
    out = tmp_path / "out.glb"
    r = CliRunner().invoke(cli, ["fix", str(p), "-o", str(out)])
    assert r.exit_code == 0, r.output
    before, after = glb.split(p.read_bytes()), glb.split(out.read_bytes())
    assert [c.type for c in after.chunks] == [JSON, BIN, OTHER]
    assert bytes(after.chunks[2].body) == b"keep me!"
    assert bytes(after.bin) == bytes(before.bin)  # SK206 edits only the JSON
    assert json.loads(bytes(after.json))["nodes"][4]["rotation"] == [0.0, 0.0, 0.0, 1.0]


def test_check_positions_in_a_glb(tmp_path):
    """SARIF regions of a GLB are byte ranges of the JSON chunk, found by the same iterator
    (and the whole file where the container is broken)."""
    from skelcli.commands.check.locate import regions

    doc = json.loads((FIXTURES / "lint" / "SK206.gltf").read_text())
    p = tmp_path / "a.glb"
    js = json.dumps(doc, separators=(",", ":")).encode()
    p.write_bytes(container(chunk(JSON, js + b" " * (-len(js) % 4))))
    r = regions(str(p), {"/nodes/4/rotation", ""})
    at = js.index(b'"rotation":[0.0,0.0,0.0,2.0]') + len(b'"rotation":')
    assert r["/nodes/4/rotation"]["byteOffset"] == 20 + at
    assert r[""] == {"byteOffset": 0, "byteLength": len(p.read_bytes())}
    p.write_bytes(container(chunk(JSON, b"{}  ", length=400)))
    assert regions(str(p), {"/nodes/4"}) == {"/nodes/4": {"byteOffset": 0, "byteLength": 24}}
