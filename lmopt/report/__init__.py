"""Figures and the HTML report of a results file (``lmopt report``, ``lmopt plot``).

:mod:`lmopt.report.data` gathers and computes each figure's data,
:mod:`lmopt.report.figures` draws it (Matplotlib, the optional ``plot`` extra),
:mod:`lmopt.report.html` assembles the self-contained page and
:mod:`lmopt.report.kinds` draws the single figures of ``lmopt plot``.
"""

__all__ = ["KINDS"]

KINDS = (
    "bode",
    "spectrum",
    "convergence",
    "poles",
    "pareto",
    "speed",
    "report",
    "complexity",
    "bifurcation",
    "step-test",
)
"""The figure kinds of ``lmopt plot`` (see :mod:`lmopt.report.kinds`)."""
