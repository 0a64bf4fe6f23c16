"""The interfaces of the stability engines, as the optimiser uses them.

An evaluator of designs needs of a stability engine either the least-damped pole of a
candidate (one at a time or a batch: :class:`LeastDampedPoles`) or the certified verdict
of a batch from one shared line (:class:`StabilityVerdicts`); :class:`StabilityEngine`
is both. :class:`~lmopt.dynamics.stability.StabilityPrecompute` implements all three; any
object with these methods (e.g. a test double) can stand in for it.

Units: poles in rad/s, margins in 1/s, admittances in Ns/m.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from lmopt.devices.admittance import Admittance
from lmopt.devices.batch import RationalBatch
from lmopt.dynamics.dense_poles import StabilityReport

__all__ = ["LeastDampedPoles", "StabilityEngine", "StabilityVerdicts"]


@runtime_checkable
class LeastDampedPoles(Protocol):
    """The certified least-damped pole of candidate devices on one model."""

    def least_damped(
        self, admittance: Admittance, margin: float = 0.0, method: str = "fast"
    ) -> tuple[complex, bool, str]:
        """``(pole, stable by margin, method used)`` of one candidate."""
        ...

    def analyse_batch(
        self,
        admittances: list[Admittance] | RationalBatch,
        margin: float = 0.0,
        method: str = "fast",
    ) -> list[StabilityReport]:
        """One report per candidate of a batch, in order."""
        ...


@runtime_checkable
class StabilityVerdicts(Protocol):
    """The certified verdict ``stable by margin`` of batches from one shared line."""

    def certified_stable(
        self, admittances: list[Admittance] | RationalBatch, margin: float = 0.0
    ) -> list[StabilityReport | None]:
        """Per candidate the line's report when it certifies the candidate stable (its
        ``sigma_line`` the line's abscissa), else None (to be analysed otherwise)."""
        ...


@runtime_checkable
class StabilityEngine(LeastDampedPoles, StabilityVerdicts, Protocol):
    """Both: the pole of one candidate or a batch, and the verdict of a batch."""
