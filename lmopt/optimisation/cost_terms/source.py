"""What a cost type's builder is given: the setup, the operating point and the term's config.

:class:`TermSource` offers the pieces several builders share (the design model,
the term's output and input indices, its frequency grid, the frequency engine's
options), so that a cost type's module holds only what is its own.
"""

from __future__ import annotations

from functools import cached_property
from typing import Any

import numpy as np

from lmopt.config import CostConfig
from lmopt.errors import InputError
from lmopt.model.setup import OperatingPoint, Setup
from lmopt.optimisation.costs import DesignModel


def design_model(setup: Setup, point: OperatingPoint | None = None) -> DesignModel:
    """The fixed part of the evaluation at one operating point (default: the first)."""
    point = point or setup.points[0]
    m = point.model
    outputs = setup.point_outputs[setup.points.index(point)]
    B = m.B[:, setup.input_indices]
    return DesignModel(
        m.M,
        m.C,
        m.K,
        B,
        setup.location,
        outputs,
        tuple(setup.input_names),
        tuple(setup.input_indices),
    )


def frequency_grid(cc: CostConfig) -> np.ndarray:
    """The cost term's frequency grid (Hz): ``log`` or ``linear`` spacing of
    ``n_frequencies`` points over ``[f_min_hz, f_max_hz]``, or the grid file's ``f_hz``
    column (strictly increasing, positive)."""
    p = cc.params
    if p.get("grid") == "file":
        path = p["grid_file"]
        key = f"{cc.key}.grid.file"
        try:
            f = np.loadtxt(path, delimiter=",", ndmin=2, comments="#")
        except ValueError:
            try:  # a header line such as "f_hz"
                f = np.loadtxt(path, delimiter=",", ndmin=2, comments="#", skiprows=1)
            except ValueError as exc:
                raise InputError(
                    f"cannot read a frequency grid: {exc}; expected one column f_hz (Hz)",
                    file=str(path),
                    key=key,
                ) from None
        except OSError as exc:
            raise InputError(f"cannot read: {exc}", file=str(path), key=key) from None
        f = f[:, 0]
        if f.size < 2 or not np.all(np.isfinite(f)) or np.any(f <= 0) or np.any(np.diff(f) <= 0):
            raise InputError(
                "expected at least two positive, strictly increasing frequencies (Hz)",
                file=str(path),
                key=key,
            )
        return f
    if p.get("grid") == "linear":
        return np.linspace(p["f_min_hz"], p["f_max_hz"], p["n_frequencies"])
    return np.logspace(np.log10(p["f_min_hz"]), np.log10(p["f_max_hz"]), p["n_frequencies"])


def engine_options(setup: Setup) -> dict[str, Any]:
    """How frequency-domain terms solve: the configured method, the baseline as reference.

    With device groups the reference is one admittance on every device column (the
    fast engine's reference system takes one): the first group's baseline admittance;
    each candidate's groups then differ from it column by column.
    """
    ref = setup.baseline.rational(setup.baseline_values)
    if setup.config.groups:
        ref = ref.parts[0]
    return {"method": setup.config.optimisation.frequency_method, "Y_ref": ref}


class TermSource:
    """One cost term's configuration ``cost`` at operating point ``point`` of ``setup``."""

    def __init__(self, setup: Setup, point: OperatingPoint, cost: CostConfig):
        self.setup, self.point, self.cost = setup, point, cost

    @property
    def params(self) -> dict[str, Any]:
        """The term's validated configuration keys (:mod:`lmopt.config.cost_keys`)."""
        return self.cost.params

    @cached_property
    def dm(self) -> DesignModel:
        """The design model at the operating point (:func:`design_model`)."""
        return design_model(self.setup, self.point)

    @cached_property
    def outputs(self) -> list[int]:
        """Indices (into the declared outputs) of the term's ``outputs``."""
        index = {o.name: i for i, o in enumerate(self.setup.outputs)}
        return [index[o] for o in self.params["outputs"]]

    def input_index(self, name: str) -> int:
        """Index (into the selected inputs) of input ``name``; InputError naming the key."""
        names = self.setup.input_names
        if name not in names:
            raise InputError(
                f"cost input '{name}' is not one of the selected inputs {names}",
                file=str(self.setup.config.path),
                key=f"{self.cost.key}.inputs",
            )
        return names.index(name)

    def frequency_grid(self) -> np.ndarray:
        """The term's frequency grid (Hz), :func:`frequency_grid`."""
        return frequency_grid(self.cost)

    def engine(self) -> dict[str, Any]:
        """The frequency engine's options, :func:`engine_options`."""
        return engine_options(self.setup)

    def fail(self, message: str, key: str) -> InputError:
        """An InputError at ``<term key>.<key>`` of the configuration."""
        return InputError(message, file=str(self.setup.config.path), key=f"{self.cost.key}.{key}")
