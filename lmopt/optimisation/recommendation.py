"""The answer of a results file: one recommended design, and what limits it.

:func:`recommend` reads the ranked records of one results file
(:func:`lmopt.optimisation.ranking.rank_records`) and picks **the simplest network
within the tie tolerance of the best cost** (:data:`~lmopt.optimisation.flags.TIE_RTOL`).
The candidates are every ranked optimum and, for an optimum flagged ``reduces_to``,
the simpler network it is (its at-bound elements taken to their limits, the cost
evaluated there and stored with the optimum): six tied networks whose extra
elements all went to their bounds recommend the one network they all reduce to.
Simplest is the fewest elements, then the lower cost.

The recommendation gives its element values with units, the improvement over the
baseline, what limits it (the constraints within :data:`ACTIVE_FRACTION` of their
limit, the bounds hit, the stability margin against the required decay rate, the
critical speed against the required one; read at the optimum it comes from) and
what the more complex networks and the ceiling (``lmopt ceiling``, when stored;
with device groups, each group's ceiling with the other groups held) would add.
When the file holds the nonlinear check (``lmopt nonlinear``, ``/nonlinear``)
it says whether that check holds the recommendation (:func:`nonlinear_verdict`): the
recommended network was checked at these values, no checked design rides better with the
nonlinear contact beyond the tie tolerance, and its nonlinear critical speed meets the
required one; otherwise it names the design the check would prefer, or why it does not
hold. :meth:`Recommendation.text` prints it as ``compare`` does, starting
``recommended:``; :meth:`Recommendation.as_dict` is the JSON form.
"""

from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass, field
from typing import Any

import yaml

from lmopt.devices.grammar import parse_expression
from lmopt.optimisation.flags import TIE_RTOL

__all__ = [
    "ACTIVE_FRACTION",
    "Recommendation",
    "nonlinear_verdict",
    "recommend",
    "recommendation_text",
    "recommendations",
]

ACTIVE_FRACTION = 0.98
"""A constraint at or above this fraction of its limit is active (it limits the design)."""

_MARGIN_ACTIVE = 1.05
"""A stability margin (or critical speed) within 5 % of the required one limits the design."""


@dataclass
class Recommendation:
    """The recommended design of one results file (units: SI, the cost's unit).

    Attributes
    ----------
    file: the results file.
    network: the optimised network the design comes from.
    layout: the recommended network's expression (``"k_y"`` when ``network`` reduces
        to a plain spring).
    layout_network: the configured network with that layout (``""`` when none is).
    reduced: the design is ``network`` with elements taken to their limits.
    removed: the elements taken to a limit, ``name -> "0"`` or ``"infinity"``.
    values, units: the recommended design's element values and units.
    n_elements: its element count.
    cost, cost_unit, baseline_cost, improvement_pct: its cost and the gain over the
        baseline, %.
    tied: every candidate within the tie tolerance of the best (names, with
        ``"L2 -> k_y"`` for a reduced one).
    bounds_hit, active_constraints: the limits it meets (text each).
    stability_margin_per_s, min_decay_rate_per_s: ``-max Re p`` over the operating
        points at the source optimum and the required one (None when not stored).
    critical_speed_m_s, critical_speed_min_m_s: likewise for the critical speed.
    more_complex: the best more complex candidate, ``{"network", "cost", "gain_pct"}``
        (gain over the recommendation, %), or None.
    ceiling: the best stored ceiling, ``{"degree", "cost", "gain_pct", "expression"}``,
        or None.
    group_ceilings: with device groups, each group's best stored ceiling (the other
        groups held at a stored design's optimum): the keys of ``ceiling`` and ``group``,
        ``held_design``, ``held_basis``.
    nonlinear: the nonlinear check's verdict (:func:`nonlinear_verdict`), or None when
        the file holds no check.
    notes: sentences of interpretation.
    """

    file: str
    network: str
    layout: str
    layout_network: str
    reduced: bool
    removed: dict[str, str]
    values: dict[str, float]
    units: dict[str, str]
    n_elements: int
    cost: float
    cost_unit: str
    baseline_cost: float
    improvement_pct: float
    tied: list[str] = field(default_factory=list)
    bounds_hit: list[str] = field(default_factory=list)
    active_constraints: list[str] = field(default_factory=list)
    stability_margin_per_s: float | None = None
    min_decay_rate_per_s: float | None = None
    critical_speed_m_s: float | None = None
    critical_speed_min_m_s: float | None = None
    more_complex: dict[str, Any] | None = None
    ceiling: dict[str, Any] | None = None
    group_ceilings: list[dict[str, Any]] = field(default_factory=list)
    nonlinear: dict[str, Any] | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def name(self) -> str:
        """How the design is named: ``L1`` or ``k_y (L1 with c_s -> 0)``."""
        if not self.reduced:
            return self.network
        gone = ", ".join(f"{n} -> {lim}" for n, lim in self.removed.items())
        head = self.layout_network or self.layout
        return f"{head} ({self.network} with {gone})"

    def values_text(self) -> str:
        return ", ".join(
            f"{n} = {v:.4g} {self.units.get(n, '')}".rstrip() for n, v in self.values.items()
        )

    def limits_text(self) -> str:
        """What limits the design, one clause each; ``nothing active`` when free."""
        parts = list(self.active_constraints) + [f"{b} at its bound" for b in self.bounds_hit]
        where = f" (at {self.network}'s optimum)" if self.reduced else ""
        if self.stability_margin_per_s is not None:
            req = self.min_decay_rate_per_s or 0.0
            tight = self.stability_margin_per_s <= _MARGIN_ACTIVE * req if req > 0 else False
            parts.append(
                f"stability margin {self.stability_margin_per_s:.4g} 1/s"
                + (f" (required {req:g}{', active' if tight else ''})" if req > 0 else "")
            )
        if self.critical_speed_m_s is not None and math.isfinite(self.critical_speed_m_s):
            req = self.critical_speed_min_m_s
            tight = req is not None and self.critical_speed_m_s <= _MARGIN_ACTIVE * req
            parts.append(
                f"critical speed {self.critical_speed_m_s:.4g} m/s"
                + (f" (required {req:g}{', active' if tight else ''})" if req else "")
            )
        return ("; ".join(parts) if parts else "nothing active") + where

    def text(self) -> str:
        """The lines ``compare`` prints: ``recommended: ...`` and indented details."""
        unit = f" {self.cost_unit}" if self.cost_unit else ""
        layout = "" if self.layout in self.name.split(" (")[0] else f" ({self.layout})"
        lines = [
            f"recommended: {self.name}{layout}: {self.values_text()}; cost "
            f"{self.cost:.6g}{unit}, {self.improvement_pct:.3g} % better than the baseline "
            f"({self.baseline_cost:.6g}{unit})"
        ]
        lines.append(f"  limited by: {self.limits_text()}")
        if len(self.tied) > 1:
            lines.append(
                f"  tied within {100 * TIE_RTOL:g} % of the best: {', '.join(self.tied)}; "
                "the simplest is recommended"
            )
        if self.more_complex is not None:
            mc = self.more_complex
            lines.append(
                f"  more complex networks add at most {mc['gain_pct']:.3g} % "
                f"({mc['network']}: {mc['cost']:.6g}{unit})"
            )
        else:
            lines.append("  more complex networks add nothing: none is better")
        if self.ceiling is not None:
            c = self.ceiling
            what = f"the ceiling (any passive device up to order {c['degree']})"
            if c["gain_pct"] <= 100 * TIE_RTOL:
                lines.append(
                    f"  {what} adds nothing beyond the tie tolerance ({c['cost']:.6g}{unit}, "
                    f"{c['gain_pct']:.2g} %): the recommended design reaches it"
                )
            else:
                lines.append(
                    f"  {what} would add {c['gain_pct']:.3g} % ({c['cost']:.6g}{unit}"
                    + (f", realised as {c['expression']}" if c["expression"] else "")
                    + ")"
                )
        for c in self.group_ceilings:
            lines.append(f"  {self._group_ceiling_text(c, unit)}")
        if self.nonlinear is not None:
            lines.append(f"  nonlinear check: {self.nonlinear['text']}")
        lines += [f"  {n}" for n in self.notes]
        return "\n".join(lines)

    def _group_ceiling_text(self, c: dict[str, Any], unit: str) -> str:
        """One group's ceiling line: what any passive device of that group would add."""
        held = (
            "the other groups at the recommended design's values"
            if c["held_design"] == self.network
            else f"the other groups at {c['held_design']}'s values"
        )
        what = (
            f"the ceiling of group {c['group']} (any passive device up to order "
            f"{c['degree']}, {held})"
        )
        if c["gain_pct"] <= 100 * TIE_RTOL:
            text = (
                f"{what} adds nothing beyond the tie tolerance ({c['cost']:.6g}{unit}, "
                f"{c['gain_pct']:.2g} %): the recommended design reaches it"
            )
        else:
            text = (
                f"{what} would add {c['gain_pct']:.3g} % ({c['cost']:.6g}{unit}"
                + (f", realised as {c['expression']}" if c["expression"] else "")
                + ")"
            )
        if c["held_design"] != self.network:
            text += f"; {c['held_design']} is not the recommended design: run `lmopt ceiling` again"
        return text

    def as_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["name"] = self.name
        out["text"] = self.text()
        return out


def _n_elements(expression: str) -> int:
    return len(parse_expression(expression).element_names())


def _limits(text: str) -> dict[str, str]:
    """``"with c_s -> infinity, k_s -> 0 the cost"`` of a reduces_to message -> limits."""
    m = re.search(r"with (.*?) the cost", text)
    if not m:
        return {}
    out = {}
    for part in m.group(1).split(","):
        name, _, lim = part.strip().partition(" -> ")
        if name and lim:
            out[name] = lim
    return out


@dataclass
class _Candidate:
    record: dict[str, Any]
    layout: str
    layout_network: str
    cost: float
    reduced: bool
    removed: dict[str, str]

    @property
    def n_elements(self) -> int:
        return _n_elements(self.layout) if self.reduced else len(self.record["values"])

    @property
    def label(self) -> str:
        r = self.record["network"]
        return f"{r} -> {self.layout_network or self.layout}" if self.reduced else r


def _candidates(records: list[dict[str, Any]]) -> list[_Candidate]:
    out = []
    for r in records:
        if r.get("rank") is None or not math.isfinite(r.get("cost", math.nan)):
            continue
        out.append(_Candidate(r, r["expression"], r["network"], float(r["cost"]), False, {}))
        red = r.get("reduced")
        if red and math.isfinite(red["cost"]):
            msg = next((f["message"] for f in r.get("flags", []) if f["flag"] == "reduces_to"), "")
            out.append(
                _Candidate(r, red["expression"], red["network"], red["cost"], True, _limits(msg))
            )
    return out


def _same_layout(a: _Candidate, b: _Candidate) -> bool:
    """The same network: the same expression, or the same configured network."""
    return a.layout == b.layout or bool(a.layout_network and a.layout_network == b.layout_network)


def _tied(a: float, b: float) -> bool:
    return abs(a - b) <= TIE_RTOL * max(abs(a), abs(b))


def _requirements(config_text: str) -> tuple[float | None, float | None]:
    """``stability.min_decay_rate`` and ``critical_speed_min`` of the stored config."""
    try:
        data = yaml.safe_load(config_text) or {}
    except yaml.YAMLError:
        return None, None
    st = data.get("stability") if isinstance(data, dict) else None
    if not isinstance(st, dict):
        return None, None

    def num(x: Any) -> float | None:
        return float(x) if isinstance(x, int | float) and not isinstance(x, bool) else None

    return num(st.get("min_decay_rate")), num(st.get("critical_speed_min"))


def _baseline_values(config_text: str) -> dict[str, float]:
    """``baseline.values`` of the stored config (empty when it gives none)."""
    try:
        data = yaml.safe_load(config_text) or {}
    except yaml.YAMLError:
        return {}
    base = data.get("baseline") if isinstance(data, dict) else None
    vals = base.get("values") if isinstance(base, dict) else None
    if not isinstance(vals, dict):
        return {}
    return {str(k): float(v) for k, v in vals.items() if isinstance(v, int | float)}


def recommend(
    records: list[dict[str, Any]],
    config_text: str = "",
    ceilings: dict[int, Any] | None = None,
    nonlinear: dict[str, Any] | None = None,
    group_ceilings: dict[str, dict[int, Any]] | None = None,
) -> Recommendation | None:
    """The recommended design of one file's ranked records (None when none is ranked).

    ``config_text``: the stored configuration (for the required margins);
    ``ceilings``: :func:`lmopt.io.ceiling_results.read_ceilings` of the file;
    ``group_ceilings``: :func:`lmopt.io.ceiling_results.read_group_ceilings` of it;
    ``nonlinear``: :func:`lmopt.io.nonlinear_results.read_nonlinear` of the file.
    """
    cands = _candidates(records)
    if not cands:
        return None
    best = min(c.cost for c in cands)
    tied = [c for c in cands if _tied(c.cost, best) or c.cost <= best]
    fewest = min(c.n_elements for c in tied)
    simplest = min((c for c in tied if c.n_elements == fewest), key=lambda c: c.cost)
    # the same layout from several networks: the one with the fewest elements of its own
    pick = min(
        (c for c in tied if _same_layout(c, simplest) and _tied(c.cost, simplest.cost)),
        key=lambda c: (len(c.record["values"]), c.cost),
    )
    r = pick.record
    kept = parse_expression(pick.layout).element_names() if pick.reduced else list(r["values"])
    values = {n: float(r["values"][n]) for n in kept}
    units = {n: str(r["units"].get(n, "")) for n in kept}
    base = float(r["baseline_cost"])
    improvement = 100.0 * (base - pick.cost) / base if base else math.nan
    bounds = [
        f["message"].split(" is at its ")[0]
        for f in r.get("flags", [])
        if f["flag"] == "at_bound" and f["message"].split(" = ")[0] in kept
    ]
    active = []
    limits = r.get("constraint_limits", {})
    for name, value in r.get("constraints", {}).items():
        lim = limits.get(name)
        if lim and math.isfinite(value) and value >= ACTIVE_FRACTION * lim:
            active.append(f"{name} = {value:.4g} (limit {lim:.4g}, active)")
    min_decay, v_min = _requirements(config_text)
    margin = r.get("stability_margin_per_s")
    crit = r.get("critical_speed_m_s")
    seen: dict[str, _Candidate] = {}
    for c in sorted(cands, key=lambda c: c.cost):
        seen.setdefault(c.label, c)
    tied_names = []
    for c in sorted(tied, key=lambda c: (c.n_elements, len(c.record["values"]), c.cost)):
        name = c.record["network"]
        if any(t.split(" ")[0] == name for t in tied_names):
            continue
        tied_names.append(f"{name} (as {c.layout_network or c.layout})" if c.reduced else name)
    richer = [c for c in cands if c.n_elements > pick.n_elements and not c.reduced]
    more = None
    if richer:
        top = min(richer, key=lambda c: c.cost)
        gain = 100.0 * (pick.cost - top.cost) / abs(pick.cost)
        if gain > 0:
            more = {"network": top.record["network"], "cost": top.cost, "gain_pct": gain}
    ceiling = None
    feasible = [c for c in (ceilings or {}).values() if c.feasible and math.isfinite(c.cost)]
    if feasible:
        ceiling = _best_ceiling(feasible, pick.cost)
    per_group = []
    for group, recs in (group_ceilings or {}).items():
        feasible = [c for c in recs.values() if c.feasible and math.isfinite(c.cost)]
        # the records computed with this recommendation held, when there are any
        feasible = [c for c in feasible if c.held_design == r["network"]] or feasible
        if feasible:
            best_c = _best_ceiling(feasible, pick.cost)
            held = min(feasible, key=lambda c: (c.cost, -int(c.degree)))
            per_group.append(
                {
                    "group": group,
                    **best_c,
                    "held_design": str(held.held_design),
                    "held_basis": str(held.held_basis),
                }
            )
    rec = Recommendation(
        file=str(r.get("file", "")),
        network=str(r["network"]),
        layout=pick.layout,
        layout_network=pick.layout_network if pick.reduced else str(r["network"]),
        reduced=pick.reduced,
        removed=pick.removed,
        values=values,
        units=units,
        n_elements=pick.n_elements,
        cost=pick.cost,
        cost_unit=str(r.get("cost_unit", "")),
        baseline_cost=base,
        improvement_pct=improvement,
        tied=tied_names,
        bounds_hit=bounds,
        active_constraints=active,
        stability_margin_per_s=None if margin is None else float(margin),
        min_decay_rate_per_s=min_decay,
        critical_speed_m_s=None if crit is None else float(crit),
        critical_speed_min_m_s=v_min,
        more_complex=more,
        ceiling=ceiling,
        group_ceilings=per_group,
    )
    rec.notes = _notes(rec, tied, pick, _baseline_values(config_text))
    if nonlinear is not None:
        rec.nonlinear = nonlinear_verdict(rec.network, r["values"], nonlinear, v_min)
    return rec


def _best_ceiling(feasible: list[Any], cost: float) -> dict[str, Any]:
    """The best of stored ceiling records (the widest order at that cost) against ``cost``."""
    c = min(feasible, key=lambda c: (c.cost, -int(c.degree)))
    return {
        "degree": int(c.degree),
        "cost": float(c.cost),
        "gain_pct": 100.0 * (cost - c.cost) / abs(cost),
        "expression": str(c.expression),
    }


def nonlinear_verdict(
    network: str,
    values: dict[str, float],
    stored: dict[str, Any],
    critical_speed_min_m_s: float | None = None,
) -> dict[str, Any]:
    """Whether the nonlinear check holds the recommendation of ``network`` at ``values``.

    Parameters
    ----------
    network, values:
        The network the recommendation comes from and its optimum's element values (SI).
    stored:
        ``/nonlinear`` as :func:`lmopt.io.nonlinear_results.read_nonlinear` reads it.
    critical_speed_min_m_s:
        The configuration's required critical speed (m/s), if any.

    Returns
    -------
    dict
        ``holds`` (True, False, or None when the check does not cover the design),
        ``prefers`` (the checked design with the lowest nonlinear comfort when it beats
        the recommendation's by more than the tie tolerance, else None),
        ``nonlinear_critical_speed_m_s``, ``linear_critical_speed_m_s`` (m/s),
        ``comfort_ratio`` (nonlinear / linear) and ``text`` (one clause for ``compare``).
    """
    from lmopt.optimisation.ranking import same_values

    designs = stored.get("designs", {})
    mine = designs.get(network)
    out: dict[str, Any] = {
        "holds": None,
        "prefers": None,
        "nonlinear_critical_speed_m_s": None,
        "linear_critical_speed_m_s": None,
        "comfort_ratio": None,
    }
    if mine is None:
        out["text"] = (
            f"{network} was not checked; run `lmopt nonlinear RESULTS --network {network}`"
        )
        return out
    if not same_values(mine, values):
        out["text"] = (
            f"stale: {network} was checked at other element values; re-run `lmopt nonlinear`"
        )
        return out

    def num(rec: dict[str, Any], key: str) -> float:
        v = rec.get(key)
        return math.nan if v is None else float(v)

    v_nl = num(mine, "nonlinear_critical_speed_m_s")
    v_lin = num(mine, "linear_critical_speed_m_s")
    ratio = num(mine, "comfort_ratio")
    comfort = num(mine, "nonlinear_comfort")
    unit = str(mine.get("comfort_unit", ""))
    out.update(
        nonlinear_critical_speed_m_s=v_nl, linear_critical_speed_m_s=v_lin, comfort_ratio=ratio
    )
    if not math.isfinite(comfort):
        out["holds"] = False
        out["text"] = f"does not hold: {network} left the rail in the nonlinear simulation"
        return out
    finite = {k: num(d, "nonlinear_comfort") for k, d in designs.items()}
    finite = {k: v for k, v in finite.items() if math.isfinite(v)}
    best = min(finite, key=lambda k: finite[k])
    if best != network and finite[best] < comfort and not _tied(finite[best], comfort):
        out["prefers"] = best
    if math.isfinite(v_nl):
        speed = f"V_crit {v_nl:.3g} m/s nonlinear against {v_lin:.3g} m/s linear"
    else:
        speed = f"no sustained limit cycle ({mine.get('critical_speed_note', '')})"
    too_slow = (
        critical_speed_min_m_s is not None and math.isfinite(v_nl) and v_nl < critical_speed_min_m_s
    )
    rank = stored.get("ranking", {})
    order = (
        "ranking unchanged"
        if not rank.get("order_changes", False)
        else f"the order of the checked designs changes (Spearman "
        f"{rank.get('rank_correlation', math.nan):.2g}), the best does not"
    )
    comfort_text = f"comfort x{ratio:.4g} nonlinear/linear"
    if out["prefers"] is None and not too_slow:
        out["holds"] = True
        out["text"] = f"holds ({order}, {speed}, {comfort_text})"
        return out
    out["holds"] = False
    why = []
    if out["prefers"] is not None:
        why.append(
            f"it would prefer {best}, nonlinear comfort {finite[best]:.4g} against "
            f"{comfort:.4g} {unit}".rstrip()
        )
    if too_slow:
        why.append(
            f"the nonlinear critical speed {v_nl:.3g} m/s is below the required "
            f"{critical_speed_min_m_s:g} m/s"
        )
    out["text"] = f"changes it: {'; '.join(why)}; {speed}, {comfort_text}"
    return out


def _notes(
    rec: Recommendation,
    tied: list[_Candidate],
    pick: _Candidate,
    baseline_values: dict[str, float],
) -> list[str]:
    """Interpretation: why the simpler network suffices."""
    notes = []
    others = sorted({c.record["network"] for c in tied} - {rec.network})
    if len(tied) > 1 and pick.n_elements < max(len(c.record["values"]) for c in tied):
        notes.append(
            "the extra elements of the tied networks go to their bounds, where they vanish "
            "or become rigid: within these bounds no frequency-dependent device does better"
            + (f" ({', '.join(others)} included)" if others else "")
        )
    if rec.n_elements == 1:
        ((name, value),) = rec.values.items()
        base = baseline_values.get(name)
        than = (
            f" ({'softer' if value < base else 'stiffer'} than the baseline's {base:.4g} "
            f"{rec.units.get(name, '')})"
            if base
            else ""
        )
        notes.append(
            f"a plain {name} = {value:.4g} {rec.units.get(name, '')} suffices: the gain over "
            f"the baseline comes from its value alone{than}"
        )
    fixed = [n for n in pick.record.get("fixed", []) if n in rec.values]
    if fixed:
        notes.append(f"{', '.join(fixed)} fixed by the configuration")
    if not rec.active_constraints and not rec.bounds_hit:
        notes.append(
            "no constraint or bound is active: the optimum is interior, set by the cost itself"
            + (" (for the free elements)" if fixed else "")
        )
    return notes


def recommendations(files: list[Any], records: list[dict[str, Any]]) -> list[Recommendation]:
    """One recommendation per results file (those with a ranked network), in file order.

    ``files``: :class:`~lmopt.io.results.ResultsFile` objects; ``records`` their ranked
    records (:func:`~lmopt.optimisation.ranking.rank_records`).
    """
    from lmopt.io.ceiling_results import read_ceilings, read_group_ceilings
    from lmopt.io.nonlinear_results import read_nonlinear

    out = []
    for f in files:
        mine = [r for r in records if r.get("file") == str(f.path)]
        try:
            ceilings = read_ceilings(f.path)
            groups = read_group_ceilings(f.path)
        except Exception:  # an older or unreadable ceiling group: no ceiling line
            ceilings, groups = {}, {}
        try:
            nonlinear = read_nonlinear(f.path, arrays=False)
        except Exception:  # an unreadable group: no nonlinear line
            nonlinear = None
        rec = recommend(mine, f.config_text, ceilings, nonlinear, groups)
        if rec is not None:
            out.append(rec)
    return out


def recommendation_text(
    recs: list[Recommendation], fmt: str = "table", several: bool = False
) -> str:
    """The recommendations as ``compare`` leads with them (``table``/``csv``: plain lines;
    ``markdown``: a bold first line and a list). ``several``: name each file."""
    blocks = []
    for rec in recs:
        lines = rec.text().splitlines()
        if fmt == "markdown":
            head = f"**{lines[0]}**" + (f" ({rec.file})" if several else "")
            blocks.append("\n".join([head, ""] + [f"* {ln.strip()}" for ln in lines[1:]]))
        else:
            blocks.append("\n".join(([f"{rec.file}:"] if several else []) + lines))
    return "\n\n".join(blocks)
