"""Types of the optional compiled EXT_meshopt_compression decoder (skelcli/file/_meshopt.c)."""

from typing_extensions import Buffer

def decode(out: Buffer, data: Buffer, count: int, stride: int, mode: int, filter: int, /) -> int:
    """0, or an error code."""
