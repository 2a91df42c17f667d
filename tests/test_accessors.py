"""Accessor decoding: component types, normalization, strides, padding, sparse, URIs."""

from __future__ import annotations

import base64
import json
import struct

import numpy as np
import pytest
from conftest import GEN

import skelcli
from skelcli.file.accessors import read_accessor
from skelcli.file.document import Document


def write(tmp_path, data: bytes, accessors, views, mime="application/octet-stream", name="a.gltf"):
    doc = {
        "asset": {"version": "2.0"},
        "buffers": [
            {
                "byteLength": len(data),
                "uri": f"data:{mime};base64," + base64.b64encode(data).decode(),
            }
        ],
        "bufferViews": views,
        "accessors": accessors,
    }
    p = tmp_path / name
    p.write_text(json.dumps(doc))
    return Document(p)


@pytest.mark.parametrize(
    "ctype,fmt,raw,norm,expect",
    [
        (5120, "b", [-128, -127, 0, 127], True, [-1, -1, 0, 1]),
        (5121, "B", [0, 51, 255, 255], True, [0, 0.2, 1, 1]),
        (5122, "h", [-32768, -32767, 0, 32767], True, [-1, -1, 0, 1]),
        (5123, "H", [0, 13107, 65535, 65535], True, [0, 0.2, 1, 1]),
        (5125, "I", [0, 1, 70000, 4294967295], False, [0, 1, 70000, 4294967295]),
        (5126, "f", [0.5, -2.0, 3.25, 1e10], False, [0.5, -2.0, 3.25, 1e10]),
    ],
)
def test_component_types_and_normalized(tmp_path, ctype, fmt, raw, norm, expect):
    data = struct.pack("<" + fmt * 4, *raw)
    data += b"\0" * (-len(data) % 4)
    doc = write(
        tmp_path,
        data,
        [{"bufferView": 0, "componentType": ctype, "count": 1, "type": "VEC4", "normalized": norm}],
        [{"buffer": 0, "byteLength": len(data)}],
    )
    got = read_accessor(doc, 0)
    assert got.shape == (1, 4) and got.dtype == np.float64
    assert np.allclose(got[0], expect, rtol=1e-7)


def test_byte_stride_interleaved(tmp_path):
    # vertex = position f32×3 + pad 4 bytes; stride 16; accessor offset 0
    data = b"".join(struct.pack("<3f4x", i, 10 * i, 100 * i) for i in range(3))
    doc = write(
        tmp_path,
        data,
        [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"}],
        [{"buffer": 0, "byteLength": len(data), "byteStride": 16}],
    )
    assert read_accessor(doc, 0).tolist() == [[0, 0, 0], [1, 10, 100], [2, 20, 200]]


def test_mat3_byte_columns_are_padded(tmp_path):
    # MAT3 of signed bytes: each 3-byte column padded to 4 bytes; columns are stored first
    cols = [[1, 2, 3], [4, 5, 6], [7, 8, 9]]
    data = b"".join(struct.pack("<3bx", *c) for c in cols)
    doc = write(
        tmp_path,
        data,
        [{"bufferView": 0, "componentType": 5120, "count": 1, "type": "MAT3"}],
        [{"buffer": 0, "byteLength": len(data)}],
    )
    m = read_accessor(doc, 0)[0]
    assert m.tolist() == [[1, 4, 7], [2, 5, 8], [3, 6, 9]]  # row-major, columns as stored


def test_mat4_column_major(tmp_path):
    data = struct.pack("<16f", *range(16))
    doc = write(
        tmp_path,
        data,
        [{"bufferView": 0, "componentType": 5126, "count": 1, "type": "MAT4"}],
        [{"buffer": 0, "byteLength": 64}],
    )
    m = read_accessor(doc, 0)[0]
    assert m[0].tolist() == [0, 4, 8, 12] and m[:, 3].tolist() == [12, 13, 14, 15]


def test_sparse_without_buffer_view_starts_from_zeros(tmp_path):
    idx = struct.pack("<2H", 1, 3)
    vals = struct.pack("<2f", 5.0, 7.0)
    data = idx + vals
    doc = write(
        tmp_path,
        data,
        [
            {
                "componentType": 5126,
                "count": 5,
                "type": "SCALAR",
                "sparse": {
                    "count": 2,
                    "indices": {"bufferView": 0, "componentType": 5123},
                    "values": {"bufferView": 1},
                },
            }
        ],
        [{"buffer": 0, "byteLength": 4}, {"buffer": 0, "byteOffset": 4, "byteLength": 8}],
    )
    assert read_accessor(doc, 0).tolist() == [0, 5, 0, 7, 0]


def test_gltf_buffer_mime_type(tmp_path):
    data = struct.pack("<f", 2.5)
    doc = write(
        tmp_path,
        data,
        [{"bufferView": 0, "componentType": 5126, "count": 1, "type": "SCALAR"}],
        [{"buffer": 0, "byteLength": 4}],
        mime="application/gltf-buffer",
    )
    assert read_accessor(doc, 0).tolist() == [2.5]


def test_sizes_checked_before_allocation(tmp_path):
    data = b"\0" * 16
    doc = write(
        tmp_path,
        data,
        [{"bufferView": 0, "componentType": 5126, "count": 2**31, "type": "MAT4"}],
        [{"buffer": 0, "byteLength": 16}],
    )
    with pytest.raises(skelcli.AssetError, match=r"/accessors/0: 2147483648 elements need"):
        read_accessor(doc, 0)


def test_glb_sparse_ibm_and_interleaved_normalized_rotation():
    asset = skelcli.load(GEN / "accessors.glb")
    ibm = asset.inverse_bind_matrices(0)
    assert ibm[0, 1, 3] == -1 and ibm[1, 1, 3] == -5  # sparse replaced matrix 1
    clip = asset.animation("Spin")
    s = clip.sampler(0)
    assert np.allclose(s.values, [[0, 0, 0, 1], [0, 0, 1, 0]])


def test_external_percent_encoded_uri():
    asset = skelcli.load(GEN / "external.gltf")
    ibm = asset.inverse_bind_matrices(0)
    assert ibm[1, 1, 3] == -1
