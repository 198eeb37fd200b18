"""What a map of a mechanism records of it (``Map.geom``): the mechanism, its
parameters and its working mode, and how its label codes read.

The RPR-2PRR's maps record a :class:`certify.geometry.Geometry`; a map of any
other mechanism a :class:`Design`. Both answer ``decode(space, code)``, so the
code that reads a map's labels (:meth:`octree.maps.Map.label_at`, the regions)
never asks which pipeline made it.
"""
from __future__ import annotations

from dataclasses import dataclass

from certify.derive import Derivation, derive
from certify.labels import decode
from certify.mechanism import Mechanism


def n_mode_bits(d: Derivation) -> int:
    """How many leg mode signs a joint label code of ``d``'s mechanism carries:
    one per two-branch leg when the derivation found the working mode a
    function of the joints alone, else 0 (:func:`certify.labels.mode_bit`)."""
    return sum(len(leg.branches) == 2 for leg in d.legs) if d.joint_modes else 0


@dataclass(frozen=True)
class Design:
    """A mechanism with its geometry and working mode, as a map records it
    (``Map.geom``)."""

    mechanism: Mechanism
    mode: int = 0

    def as_dict(self) -> dict:
        return self.mechanism.geometry_dict()

    @property
    def name(self) -> str:
        return self.mechanism.name

    def decode(self, space: int, code: int) -> dict:
        """The label fields of a code of this mechanism's maps
        (:func:`certify.labels.decode` with the mechanism's mode signs; the
        derivation is cached, :func:`certify.derive.derive`)."""
        return decode(space, code, n_mode_bits(derive(self.mechanism)))
