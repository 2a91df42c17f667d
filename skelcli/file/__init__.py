"""The file layer: a glTF asset as bytes and JSON, and nothing about skeletons.

``document`` (the JSON, the bytes as read, buffers, URIs; size-checked, never outside the
asset's folder), ``glb`` (the GLB container: its one chunk iterator), ``jsonspans`` (source
positions of JSON pointers), ``views`` (a bufferView's bytes, bounds checked, decoded where
compressed), ``accessors`` (typed arrays of accessor data, sparse and normalized), ``meshopt`` / ``draco`` (compressed data), ``bvh`` (BVH motion files as text),
``edit`` (the byte-preserving editor `skelcli fix` writes with), ``fp`` (numpy's floating-point
warnings off, cheaply when nested).

May import: the standard library, numpy, ``skelcli.errors``, ``skelcli.limits``. Nothing above.
"""
