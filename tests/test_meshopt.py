"""EXT_meshopt_compression decoding (skelcli/meshopt.py) against meshoptimizer's own output.

- vectors: every mode and filter, encoded and decoded by meshoptimizer 1.3.0 (npm), byte for byte;
- hand-computed streams from the specification's own examples;
- the meshopt bufferViews of real gltfpack / glTF-Transform outputs against their decoded twins;
- hostile streams (every truncation, every wrong header byte, lying and huge counts, wrong
  strides, fuzzed bytes): AssetError, never another exception, nothing huge allocated;
- the compiled path (skelcli.file._meshopt, when built) gives the pure path's bytes.
"""

from __future__ import annotations

import json
import random
import struct
from pathlib import Path

import numpy as np
import pytest

from skelcli.errors import AssetError
from skelcli.file import meshopt
from skelcli.file.meshopt import decode_view

HERE = Path(__file__).resolve().parent
FIX = HERE.parent / "fixtures" / "compressed"
VECTORS = json.loads((FIX / "vectors" / "index.json").read_text())["vectors"]
PATHS = (True, False) if meshopt._fast is not None else (True,)  # pure, and compiled when built
MODELS = sorted(p for p in (FIX / "models").glob("*.glb") if not p.name.endswith(".twin.glb"))


def vector(name: str) -> tuple[bytes, bytes, dict]:
    return (
        (FIX / "vectors" / f"{name}.bin").read_bytes(),
        (FIX / "vectors" / f"{name}.raw").read_bytes(),
        VECTORS[name],
    )


def decode(enc: bytes, v: dict, pure: bool = True) -> bytes:
    return decode_view(enc, v["count"], v["byteStride"], v["mode"], v["filter"], pure=pure)


# ---------------------------------------------------------------- meshoptimizer's vectors


def test_vectors_cover_every_mode_and_filter():
    kinds = {(v["mode"], v["filter"]) for v in VECTORS.values()}
    assert kinds == {("ATTRIBUTES", f) for f in meshopt.FILTERS} | {
        ("TRIANGLES", "NONE"),
        ("INDICES", "NONE"),
    }
    strides = {v["byteStride"] for v in VECTORS.values() if v["mode"] == "ATTRIBUTES"}
    assert {4, 8, 12, 16, 64, 256} <= strides
    # blocks: several attribute blocks (count > elements per block) and partial groups
    assert any(
        v["count"] > meshopt.block_elements(v["byteStride"])
        for v in VECTORS.values()
        if v["mode"] == "ATTRIBUTES"
    )
    assert any(v["count"] % 16 for v in VECTORS.values() if v["mode"] == "ATTRIBUTES")


@pytest.mark.parametrize("name", sorted(VECTORS))
def test_vector_decodes_to_meshoptimizers_bytes(name):
    enc, raw, v = vector(name)
    assert decode(enc, v) == raw


def test_attribute_groups_use_all_four_delta_widths():
    """The vectors exercise zero, 2-bit, 4-bit and literal groups (read from the streams)."""
    seen = set()
    for name, v in VECTORS.items():
        if v["mode"] == "ATTRIBUTES" and v["count"]:
            enc, _, _ = vector(name)
            seen |= set(meshopt._group_offsets(enc, v["count"], v["byteStride"])[1])
    assert seen == {0, 1, 2, 3}


# ---------------------------------------------------------------- hand-computed streams


def _attr_stream(groups: list[bytes], modes: list[int], stride: int, baseline: bytes) -> bytes:
    """One block of <= 16 elements: per byte a header byte then its group."""
    body = b"".join(bytes([m]) + g for m, g in zip(modes, groups))
    tail = bytes(max(32, stride) - stride) + baseline
    return b"\xa0" + body + tail


def test_spec_example_4bit_sentinel_group():
    """Appendix A's example: 10 bytes encode 16 deltas -1 -4 -3 26 -91 0 -6 6 -4 -4 5 -5 1 -1 0 0."""
    group = bytes([0x17, 0x5F, 0xF0, 0xBC, 0x77, 0xA9, 0x21, 0x00, 0x34, 0xB5])
    enc = _attr_stream([group, b"", b"", b""], [2, 0, 0, 0], 4, bytes([100, 1, 2, 3]))
    out = np.frombuffer(decode_view(enc, 16, 4, "ATTRIBUTES", pure=True), np.uint8).reshape(16, 4)
    deltas = [-1, -4, -3, 26, -91, 0, -6, 6, -4, -4, 5, -5, 1, -1, 0, 0]
    assert out[:, 0].tolist() == [(100 + s) % 256 for s in np.cumsum(deltas)]
    assert out[:, 1:].tolist() == [[1, 2, 3]] * 16  # zero groups keep the baseline


def _encode_literal(rows: np.ndarray) -> bytes:
    """The simplest valid ATTRIBUTES encoder: every group literal (header bits 3), zigzag deltas."""
    count, stride = rows.shape
    prev = rows[-1].copy() if count else np.zeros(stride, np.uint8)  # any baseline will do
    out = bytearray(b"\xa0")
    bs = meshopt.block_elements(stride)
    base = prev.copy()
    for first in range(0, count, bs):
        block = rows[first : first + bs]
        n = len(block)
        na = (n + 15) & ~15
        d = (block.astype(np.int16) - np.vstack([prev[None], block[:-1]]).astype(np.int16)) & 255
        zz = (((d << 1) ^ np.where(d & 0x80, 0xFF, 0)) & 255).astype(np.uint8)
        zz = np.vstack([zz, np.zeros((na - n, stride), np.uint8)])
        for k in range(stride):
            ng = na >> 4
            out += bytes([0xFF] * ((ng + 3) >> 2)) + zz[:, k].tobytes()
        prev = block[-1]
    return bytes(out) + bytes(max(32, stride) - stride) + base.tobytes()


def test_literal_encoder_round_trips_random_rows():
    rng = np.random.default_rng(3)
    for count, stride in [(1, 4), (16, 8), (257, 12), (300, 64), (70, 256)]:
        rows = rng.integers(0, 256, (count, stride), dtype=np.uint8)
        assert (
            decode_view(_encode_literal(rows), count, stride, "ATTRIBUTES", pure=True)
            == rows.tobytes()
        )


def test_2bit_and_literal_groups_by_hand():
    # 2-bit: fields 0,1,2,3(sentinel) ... ; zigzag 1 -> -1, 2 -> 1; sentinel byte 0x10 -> 8
    two = bytes([0b00011011, 0, 0, 0]) + bytes([0x10])
    lit = bytes(range(16))  # literal zigzag bytes 0..15 -> 0,-1,1,-2,2,...
    enc = _attr_stream([two, lit, b"", b""], [1, 3, 0, 0], 4, bytes(4))
    out = np.frombuffer(decode_view(enc, 16, 4, "ATTRIBUTES", pure=True), np.uint8).reshape(16, 4)
    assert out[:4, 0].tolist() == [0, 255, 0, 8]  # 0, -1, +1, +8 (mod 256)
    zz = [(v >> 1) ^ -(v & 1) for v in range(16)]
    assert out[:, 1].tolist() == [s % 256 for s in np.cumsum(zz)]


def test_leb128_examples_from_the_spec():
    assert meshopt._varint(bytes([0x7F]), 0) == (0x7F, 1)
    assert meshopt._varint(bytes([0x81, 0x04]), 0) == (0x201, 2)
    # The spec's third example says 0x1fd005, which reads the groups most significant first;
    # unsigned LEB128 (the spec's own definition, and meshoptimizer's decoder, which the
    # seq_jumps vectors exercise) gives 0x7f | 0x20 << 7 | 0x05 << 14.
    assert meshopt._varint(bytes([0xFF, 0xA0, 0x05]), 0) == (0x7F | 0x20 << 7 | 0x05 << 14, 3)
    # at most 5 bytes are read, bits past 32 dropped, as meshoptimizer does
    assert meshopt._varint(bytes([0xFF] * 6), 0) == (0xFFFFFFFF, 5)


def test_index_sequence_by_hand():
    # deltas +5, -2, +97 on baseline 0: v = zigzag(d) << 1 | 0 = 20, 6, 388 (0x84 0x03)
    enc = bytes([0xD1, 20, 6, 0x84, 0x03, 0, 0, 0, 0])
    assert np.frombuffer(decode_view(enc, 3, 4, "INDICES", pure=True), "<u4").tolist() == [
        5,
        3,
        100,
    ]
    # baseline 1 runs independently: index 7 on baseline 1, then +1 on baseline 0
    enc = bytes([0xD1, (14 << 1) | 1, (2 << 1) | 0, 0, 0, 0, 0])
    assert np.frombuffer(decode_view(enc, 2, 2, "INDICES", pure=True), "<u2").tolist() == [7, 1]


def test_triangles_by_hand():
    # 0xfe + data 0x00: restart next; a, b, c = next -> (0, 1, 2); edges (1,0) (2,1) (0,2).
    # 0x00: edge 0 = (0, 2) and c = next -> (0, 2, 3)
    enc = bytes([0xE1, 0xFE, 0x00, 0x00]) + bytes(16)
    assert np.frombuffer(decode_view(enc, 6, 4, "TRIANGLES", pure=True), "<u4").tolist() == [
        0,
        1,
        2,
        0,
        2,
        3,
    ]
    # 0xff + 0xf0 + explicit deltas: a = last + 10, b = last + 1 (=11), c = next (0)
    enc = bytes([0xE1, 0xFF, 0xF0, 20, 2]) + bytes(16)
    assert np.frombuffer(decode_view(enc, 3, 2, "TRIANGLES", pure=True), "<u2").tolist() == [
        10,
        11,
        0,
    ]


def test_exponential_filter_by_hand():
    vals = [(-2, 3, 0.75), (1, -5, -10.0), (0, 0, 0.0), (-23, 1 << 22, 0.5), (10, -1, -1024.0)]
    raw = b"".join(struct.pack("<i", (e << 24) | (m & 0xFFFFFF)) for e, m, _ in vals)
    out = meshopt._apply_filter(np.frombuffer(raw, np.uint8).reshape(-1, 4).copy(), "EXPONENTIAL")
    assert out.view("<f4").ravel().tolist() == [r for _, _, r in vals]


def test_quaternion_filter_agrees_with_the_spec_formula_to_one_unit():
    """The specification's pseudo-code (float64 here) and the decoder differ by at most 1 unit."""
    enc, raw, v = vector("quat_all_bits")
    rows = meshopt._decode_attributes(enc, v["count"], 8).view("<i2").astype(np.int64)
    one = (rows[:, 3] | 3).astype(float)
    x, y, z = (rows[:, j] / one / np.sqrt(2) for j in range(3))
    w = np.sqrt(np.maximum(0, 1 - x * x - y * y - z * z))
    qc = rows[:, 3] & 3
    spec = np.zeros((len(rows), 4))
    n = np.arange(len(rows))
    for j, val in enumerate((w, x, y, z)):
        spec[n, (qc + j) & 3] = np.round(val * 32767)
    got = np.frombuffer(raw, "<i2").reshape(-1, 4)
    assert np.abs(got - spec).max() <= 1
    assert (got == spec).mean() > 0.99


def test_quaternion_filter_by_hand():
    # x = y = z = 0, 1.0 at K = 16 with the dropped component index qc: w = 1 lands in slot qc
    for qc in range(4):
        raw = np.array([[0, 0, 0, (32767 & ~3) | qc]], "<i2").view(np.uint8)
        out = meshopt._apply_filter(raw.copy(), "QUATERNION").view("<i2").ravel().tolist()
        assert out == [32767 if j == qc else 0 for j in range(4)]
    # x = one (K = 12: one = 2047): x component sqrt(1/2), w = sqrt(1/2)
    raw = np.array([[2047, 0, 0, 2044 | 0]], "<i2").view(np.uint8)
    out = meshopt._apply_filter(raw.copy(), "QUATERNION").view("<i2").ravel().tolist()
    assert out == [23170, 23170, 0, 0]  # round(32767 / sqrt 2) = 23170


def test_octahedral_filter_by_hand_and_unit_length():
    raw = np.array([[127, 0, 127, 55], [0, 0, 127, -9], [0, -127, 127, 1]], "i1").view(np.uint8)
    out = meshopt._apply_filter(raw.copy(), "OCTAHEDRAL").view("i1").tolist()
    assert out == [[127, 0, 0, 55], [0, 0, 127, -9], [0, -127, 0, 1]]
    # every valid 8-bit input decodes to a vector of length 127 (to rounding), w untouched
    g = np.arange(-127, 128)
    xy = np.array([(x, y) for x in g[::3] for y in g[::3]], np.int8)
    raw = np.column_stack([xy, np.full(len(xy), 127, np.int8), np.arange(len(xy)).astype(np.int8)])
    out = meshopt._apply_filter(raw.view(np.uint8).copy(), "OCTAHEDRAL").view("i1").astype(float)
    assert np.abs(np.linalg.norm(out[:, :3], axis=1) - 127).max() < 1.5
    assert (out[:, 3] == raw[:, 3]).all()


# ---------------------------------------------------------------- real files vs their twins


def _glb(path: Path) -> tuple[dict, bytes]:
    data = path.read_bytes()
    n = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20 : 20 + n])
    rest = data[20 + n :]
    return doc, (rest[8 : 8 + struct.unpack_from("<I", rest, 0)[0]] if rest else b"")


def _view_bytes(doc: dict, binary: bytes, i: int) -> bytes:
    bv = doc["bufferViews"][i]
    ext = bv.get("extensions", {}).get("EXT_meshopt_compression")
    if ext is None:
        assert bv["buffer"] == 0
        return binary[bv.get("byteOffset", 0) : bv.get("byteOffset", 0) + bv["byteLength"]]
    assert ext["buffer"] == 0  # the data-less fallback buffer is never read
    off = ext.get("byteOffset", 0)
    out = decode_view(
        binary[off : off + ext["byteLength"]],
        ext["count"],
        ext["byteStride"],
        ext["mode"],
        ext.get("filter", "NONE"),
        pure=True,
    )
    assert len(out) == bv["byteLength"]
    return out


SIZES = {5120: 1, 5121: 1, 5122: 2, 5123: 2, 5125: 4, 5126: 4}
WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 12, "MAT4": 16}


def _accessor(doc: dict, binary: bytes, i: int) -> tuple[tuple, np.ndarray]:
    """(component type, type, count, normalized) and the packed element bytes (count, size)."""
    a = doc["accessors"][i]
    key = (a["componentType"], a["type"], a["count"], a.get("normalized", False))
    size = SIZES[a["componentType"]] * WIDTH[a["type"]]
    assert "sparse" not in a
    bv = doc["bufferViews"][a["bufferView"]]
    view = np.frombuffer(_view_bytes(doc, binary, a["bufferView"]), np.uint8)
    stride = bv.get("byteStride", size)
    start = a.get("byteOffset", 0)
    rows = np.lib.stride_tricks.as_strided(view[start:], (a["count"], size), (stride, 1))
    return key, rows.copy()


def _paths(doc: dict):
    """Accessors by their role, a key the twin shares with the compressed file."""
    for m, mesh in enumerate(doc.get("meshes", [])):
        for p, prim in enumerate(mesh["primitives"]):
            for name, acc in prim["attributes"].items():
                yield f"/meshes/{m}/primitives/{p}/attributes/{name}", acc, None
            if "indices" in prim:
                yield f"/meshes/{m}/primitives/{p}/indices", prim["indices"], None
    for s, skin in enumerate(doc.get("skins", [])):
        if "inverseBindMatrices" in skin:
            yield f"/skins/{s}/inverseBindMatrices", skin["inverseBindMatrices"], None
    for a, anim in enumerate(doc.get("animations", [])):
        for s, smp in enumerate(anim["samplers"]):
            yield f"/animations/{a}/samplers/{s}/input", smp["input"], None
            yield f"/animations/{a}/samplers/{s}/output", smp["output"], None


def _meshopt_filters(doc: dict, acc: int) -> str:
    bv = doc["bufferViews"][doc["accessors"][acc]["bufferView"]]
    return bv.get("extensions", {}).get("EXT_meshopt_compression", {}).get("filter", "NONE")


MESHOPT_MODELS = [
    p for p in MODELS if "EXT_meshopt_compression" in _glb(p)[0].get("extensionsUsed", [])
]


def test_fixture_set_is_complete():
    names = {p.name for p in MODELS}
    for base in ("RiggedSimple", "SimpleSkin", "Fox", "03_all_animations", "defects"):
        for kind in ("gltfpack", "meshopt", "quantize", "draco"):
            assert f"{base}.{kind}.glb" in names
    assert len(MESHOPT_MODELS) == 10
    total = sum(p.stat().st_size for p in FIX.rglob("*") if p.is_file())
    assert total < 1_300_000


@pytest.mark.parametrize("path", MESHOPT_MODELS, ids=lambda p: p.name)
def test_meshopt_views_decode_to_the_twins_accessors(path):
    doc, binary = _glb(path)
    twin, twin_bin = _glb(path.with_name(path.name[:-4] + ".twin.glb"))
    assert "EXT_meshopt_compression" not in twin.get("extensionsUsed", [])
    ours, theirs = {k: a for k, a, _ in _paths(doc)}, {k: a for k, a, _ in _paths(twin)}
    assert ours.keys() == theirs.keys()
    compared, filters = 0, set()
    for key, acc in ours.items():
        (meta, rows), (tmeta, trows) = (
            _accessor(doc, binary, acc),
            _accessor(twin, twin_bin, theirs[key]),
        )
        assert meta == tmeta, key
        assert rows.tobytes() == trows.tobytes(), key
        compared += 1
        filters.add(_meshopt_filters(doc, acc))
    assert compared >= 3 and "QUATERNION" in filters  # every tool output has filtered rotations


# ---------------------------------------------------------------- hostile streams

SMALL = [
    "attr_s12_n100_mixed",
    "oct_s4_b8",
    "tri_grid_s2",
    "tri_random_s4",
    "seq_bimodal_s2",
    "seq_jumps_s4",
]


@pytest.mark.parametrize("name", SMALL)
def test_every_truncation_and_extension_is_refused(name):
    enc, _, v = vector(name)
    for pure in PATHS:
        for n in range(len(enc)):
            with pytest.raises(AssetError):
                decode(enc[:n], v, pure)
        for extra in (b"\0", b"\0" * 7):
            with pytest.raises(AssetError):
                decode(enc + extra, v, pure)


@pytest.mark.parametrize("name", ["attr_s4_n17_smooth", "tri_grid_s4", "seq_strip_s2"])
def test_every_wrong_header_byte_is_refused(name):
    enc, raw, v = vector(name)
    for b in range(256):
        bad = bytes([b]) + enc[1:]
        if b == enc[0]:
            assert decode(bad, v) == raw
        else:
            with pytest.raises(AssetError, match="starts with byte"):
                decode(bad, v)


def test_newer_codec_versions_are_named():
    enc, _, v = vector("attr_s4_n17_smooth")
    with pytest.raises(AssetError, match="newer codec version"):
        decode(b"\xa1" + enc[1:], v)


@pytest.mark.parametrize(
    "name,delta",
    [
        ("attr_s16_n257_random", 16 * 256),
        ("attr_s4_n300_mixed", -60),
        ("attr_s12_n100_random", 64),
        ("tri_random_s4", -3),
        ("tri_grid_s2", 3000),
        ("seq_strip_s4", 1),
        ("seq_strip_s4", -1),
        ("seq_random_s2", 7),
    ],
)
def test_lying_counts_are_refused(name, delta):
    """No bitstream stores its count, so a lie is caught only when the stream cannot be parsed
    with it (a TRIANGLES stream can parse under a nearby count, for meshoptimizer too)."""
    enc, _, v = vector(name)
    with pytest.raises(AssetError):
        decode_view(enc, v["count"] + delta, v["byteStride"], v["mode"], v["filter"], pure=True)


@pytest.mark.parametrize(
    "mode,stride", [("ATTRIBUTES", 4), ("ATTRIBUTES", 256), ("TRIANGLES", 4), ("INDICES", 2)]
)
def test_huge_counts_are_refused_before_allocating(mode, stride, monkeypatch):
    def no_alloc(*a, **k):
        raise AssertionError("allocated")

    monkeypatch.setattr(meshopt, "_decode_attributes", no_alloc)
    monkeypatch.setattr(meshopt, "_decode_triangles", no_alloc)
    monkeypatch.setattr(meshopt, "_decode_sequence", no_alloc)
    monkeypatch.setattr(meshopt, "_fast", None)
    data = bytes([meshopt.HEADERS[mode]]) + bytes(200)
    for count in (3 * 10**6, 3 * 10**9, 3 * 2**40):
        with pytest.raises(AssetError, match=r"cannot hold|limit"):
            decode_view(data, count, stride, mode)
    with pytest.raises(AssetError, match="limit"):
        decode_view(data, 3 * 2**29, stride, mode)


def test_min_encoded_size_is_exact_for_all_zero_groups():
    """A stream of all-zero groups is the shortest possible; one byte less is refused up front."""
    for stride, count in [(4, 1), (4, 257), (16, 600), (256, 65), (12, 0)]:
        bs = meshopt.block_elements(stride)
        body = b""
        for first in range(0, count, bs):
            ng = (min(bs, count - first) + 15) >> 4
            body += bytes(stride * ((ng + 3) >> 2))
        enc = b"\xa0" + body + bytes(max(32, stride))
        assert len(enc) == meshopt.min_encoded_size(count, stride, "ATTRIBUTES")
        assert decode_view(enc, count, stride, "ATTRIBUTES", pure=True) == bytes(count * stride)
        if count:
            with pytest.raises(AssetError, match="cannot hold"):
                decode_view(enc[:-1], count, stride, "ATTRIBUTES")


@pytest.mark.parametrize(
    "count,stride,mode,filter",
    [
        (10, 6, "ATTRIBUTES", "NONE"),
        (10, 260, "ATTRIBUTES", "NONE"),
        (10, 0, "ATTRIBUTES", "NONE"),
        (10, 12, "ATTRIBUTES", "OCTAHEDRAL"),
        (10, 4, "ATTRIBUTES", "QUATERNION"),
        (10, 6, "ATTRIBUTES", "EXPONENTIAL"),
        (4, 2, "TRIANGLES", "NONE"),
        (3, 3, "TRIANGLES", "NONE"),
        (3, 1, "INDICES", "NONE"),
        (3, 8, "INDICES", "NONE"),
        (3, 4, "INDICES", "OCTAHEDRAL"),
        (3, 4, "TRIANGLES", "EXPONENTIAL"),
        (3, 4, "STRIPS", "NONE"),
        (3, 4, "ATTRIBUTES", "COLOR"),
        (-1, 4, "ATTRIBUTES", "NONE"),
        (1.5, 4, "ATTRIBUTES", "NONE"),
        (True, 4, "ATTRIBUTES", "NONE"),
    ],
)
def test_layouts_the_spec_forbids_are_refused(count, stride, mode, filter):
    with pytest.raises(AssetError, match="EXT_meshopt_compression"):
        decode_view(bytes(300), count, stride, mode, filter)


def test_fuzzed_streams_decode_or_raise_asset_error():
    """Random byte flips in real streams: the right number of bytes, or AssetError (by case count)."""
    rng = random.Random(9)
    names = sorted(VECTORS)
    outcomes = {"ok": 0, "error": 0}
    for case in range(600):
        enc, _, v = vector(names[case % len(names)])
        buf = bytearray(enc)
        for _ in range(rng.randint(1, 4)):
            buf[rng.randrange(len(buf))] = rng.randrange(256)
        try:
            out = decode(bytes(buf), v)
            assert len(out) == v["count"] * v["byteStride"]
            outcomes["ok"] += 1
        except AssetError:
            outcomes["error"] += 1
    assert outcomes["ok"] > 50 and outcomes["error"] > 50


def test_memoryview_slices_and_empty_streams():
    enc, raw, v = vector("tri_random_s4")
    glb_like = bytearray(b"x" * 13 + enc + b"y" * 5)  # the caller passes a view into a GLB chunk
    view = memoryview(glb_like)[13 : 13 + len(enc)]
    for pure in PATHS:
        assert decode_view(view, v["count"], 4, "TRIANGLES", pure=pure) == raw
        assert decode_view(bytes([0xE1]) + bytes(16), 0, 2, "TRIANGLES", pure=pure) == b""
        assert decode_view(bytes([0xD1]) + bytes(4), 0, 4, "INDICES", pure=pure) == b""
        assert (
            decode_view(bytes([0xA0]) + bytes(32), 0, 8, "ATTRIBUTES", "QUATERNION", pure=pure)
            == b""
        )


def test_error_is_one_line_without_pointer():
    enc, _, v = vector("tri_grid_s2")
    with pytest.raises(AssetError) as e:
        decode(enc[:-1], v)
    assert e.value.pointer == "" and "\n" not in str(e.value) and "TRIANGLES" in str(e.value)


# ---------------------------------------------------------------- compiled path

needs_c = pytest.mark.skipif(
    meshopt._fast is None, reason="skelcli.file._meshopt not built (no C compiler)"
)


@needs_c
@pytest.mark.parametrize("name", sorted(VECTORS))
def test_compiled_path_gives_identical_bytes(name):
    enc, _raw, v = vector(name)
    assert decode(enc, v, pure=False) == decode(enc, v, pure=True)


@needs_c
def test_compiled_path_matches_pure_on_fuzz():
    rng = random.Random(17)
    names = sorted(VECTORS)
    for case in range(1500):
        enc, _, v = vector(names[case % len(names)])
        buf = bytearray(enc)
        if case % 3:
            for _ in range(rng.randint(1, 3)):
                buf[rng.randrange(len(buf))] = rng.randrange(256)
        results = []
        for pure in (True, False):
            try:
                results.append(decode(bytes(buf), v, pure=pure))
            except AssetError:
                results.append("error")
        assert results[0] == results[1], (case, names[case % len(names)])


@needs_c
@pytest.mark.parametrize(
    "filter,stride",
    [
        ("OCTAHEDRAL", 4),
        ("OCTAHEDRAL", 8),
        ("QUATERNION", 8),
        ("EXPONENTIAL", 4),
        ("EXPONENTIAL", 12),
    ],
)
def test_compiled_filters_match_pure_on_random_inputs(filter, stride):
    rng = np.random.default_rng(5)
    for count in (1, 3, 4, 17, 1000):
        rows = rng.integers(0, 256, (count, stride), dtype=np.uint8)
        if filter == "EXPONENTIAL":  # keep exponents in the valid range [-100, 100]
            rows[:, 3::4] = (
                rng.integers(-100, 101, (count, stride // 4)).astype(np.int8).view(np.uint8)
            )
        enc = _encode_literal(rows)
        assert decode_view(enc, count, stride, "ATTRIBUTES", filter) == decode_view(
            enc, count, stride, "ATTRIBUTES", filter, pure=True
        )
