"""What `skelcli check` reports (``Finding``) and the options it runs with (``Options``):
plain data, so the formats and the result cache need nothing of the reader."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from ...rules import BY_CODE

if TYPE_CHECKING:
    from ..motion.contracts import Contract


@dataclass(frozen=True)
class Finding:
    code: str
    severity: str
    pointer: str
    message: str
    gltf_validator: str | None
    magnitude: float | None = None  # sized rules: the largest displacement / the skeleton's extent
    # the nodes a finding on a whole skin is about (SK305: the joints whose bind pose differs),
    # for the pictures that circle them; the text formats show the pointer and the message
    related_nodes: tuple[int, ...] = ()

    @property
    def name(self) -> str:
        return BY_CODE[self.code].name


@dataclass
class Options:
    tolerance: float | None = None  # replaces every rule's own threshold (``--tolerance``)
    thresholds: dict[str, float] = field(default_factory=dict)  # per rule (config ``thresholds``)
    max_joints: int = 256
    max_depth: int = 64
    allow_outside: bool = False
    humanoid: bool = False  # humanoid rules on rigs without a map too (automatic map)
    map_file: str | None = None  # a `skelcli humanoid -o` map completing / replacing the file's
    clips: tuple[Contract, ...] = ()  # clip contracts ([tool.skelcli.clips]): the motion rules
