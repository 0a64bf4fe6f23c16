"""``lmopt check``: validate a config and print the model, networks and baseline."""

from __future__ import annotations

import json
from pathlib import Path

import click
import numpy as np

from lmopt.cli.options import EXIT_HELP, handle_errors, json_option
from lmopt.formatting import format_complex, json_safe


@click.command(epilog=EXIT_HELP)
@click.argument("config", type=click.Path(path_type=Path))
@json_option
@handle_errors
def check(config: Path, as_json: bool) -> None:
    """The dry run of ``lmopt optimise CONFIG``: every check it makes, then a summary.

    Whatever ``optimise`` would reject, ``check`` rejects (exit status 2). The
    summary shows each network's Y(s) with the configuration's fixed values, and
    each cost, report and constraint term at the baseline, evaluated exactly as
    ``optimise`` evaluates it.
    """
    import lmopt

    summary = lmopt.check(config)
    if as_json:
        click.echo(json.dumps(json_safe(summary), indent=2))
        return
    b = summary["baseline"]
    lines = [
        f"config      {summary['config']}",
        f"model       n = {summary['n_dofs']} DOFs",
        f"location    r = {summary['r_devices']} devices ({summary['location']}): "
        + ", ".join(summary["devices"]),
        f"inputs      {', '.join(summary['inputs'])}",
        "outputs     "
        + (", ".join(f"{o['name']} ({o['kind']}, {o['unit']})" for o in summary["outputs"]) or "-"),
        "networks",
    ]
    for n in summary["networks"]:
        per = n["states_per_device"]
        if isinstance(per, dict):  # several device groups: per group
            per = ", ".join(f"{g} {q}" for g, q in per.items())
        lines.append(
            f"  {n['name']:<8} {n['expression']:<40} states/device {per}, total {n['total_states']}"
        )
        vals = ", ".join(
            f"{k}={v:.4g}" + ("" if k in n["free"] else " (fixed)") for k, v in n["values"].items()
        )
        lines.append(f"  {'':<8} at {vals}:")
        lines.append(f"  {'':<8} Y(s) = {n['admittance']}")
    vals = ", ".join(f"{k}={v:.4g}" for k, v in b["values"].items())
    lines.append(f"baseline    {b['network']} ({vals})")
    if b["cost"] is not None:
        lines.append(f"  cost (as optimise evaluates it): {b['cost']:.6g} {b['cost_unit']}")
        for label, what in (
            ("cost term", "cost_terms"),
            ("report", "report_terms"),
            ("constraint", "constraint_values"),
        ):
            for name, v in b[what].items():
                lines.append(f"    {label:<10} {name}: {v:.6g}")
    lines.append(
        f"  stable: {'yes' if b['stable'] else 'NO'}; stability margin "
        f"{b['stability_margin_per_s']:.6g} 1/s; least damped pole "
        f"{format_complex(b['least_damped_pole'])} rad/s; min damping ratio "
        f"{b['min_damping_ratio']:.4g}"
    )
    if len(b["operating_points"]) > 1:
        lines.append("  at each operating point:")
        for op in b["operating_points"]:
            sp = "" if op["speed_m_s"] is None else f" ({op['speed_m_s']:g} m/s)"
            lines.append(
                f"    {op['name']}{sp}: stable {'yes' if op['stable'] else 'NO'}, margin "
                f"{op['stability_margin_per_s']:.4g} 1/s, least damped "
                f"{format_complex(op['least_damped_pole'])} rad/s"
            )
    lines.append(f"  poles at {b['operating_points'][0]['name']} (rad/s):")
    for p in b["poles"]:
        f_hz = abs(p) / (2 * np.pi)
        zeta = -p.real / abs(p) if abs(p) > 0 else 0.0
        lines.append(f"    {format_complex(p):>28}   {f_hz:9.4g} Hz  zeta {zeta:.4g}")
    click.echo("\n".join(lines))
