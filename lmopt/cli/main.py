"""The ``lmopt`` command line: thin commands that parse arguments and call the driver.

Exit status: 0 success; 1 some network failed (results for the others are
written); 2 bad input (one paragraph on stderr, no traceback); 130 interrupted.
"""

from __future__ import annotations

import functools
import json
import sys
from pathlib import Path

import click
import numpy as np

from lmopt import __version__
from lmopt.errors import InputError
from lmopt.formatting import format_complex, json_safe

EXIT_FAILED = 1
EXIT_INPUT = 2
EXIT_INTERRUPTED = 130


def _guard(fn):
    """Turn InputError into a one-paragraph message and exit 2; Ctrl-C into exit 130."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except InputError as exc:
            click.echo(f"lmopt: error: {exc.paragraph()}", err=True)
            sys.exit(EXIT_INPUT)
        except Exception as exc:
            # NLopt's Python wrapper calls the objective again after a Ctrl-C inside it,
            # so the KeyboardInterrupt can surface wrapped in SystemError (as its cause)
            chain: list[BaseException] = []
            cause: BaseException | None = exc
            while cause is not None and cause not in chain:
                chain.append(cause)
                cause = cause.__cause__ or cause.__context__
            if not any(isinstance(c, KeyboardInterrupt) for c in chain):
                raise
            click.echo(
                "lmopt: interrupted; finished networks are kept in the results file", err=True
            )
            sys.exit(EXIT_INTERRUPTED)
        except KeyboardInterrupt:
            click.echo(
                "lmopt: interrupted; finished networks are kept in the results file", err=True
            )
            sys.exit(EXIT_INTERRUPTED)

    return wrapper


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="lmopt")
def main() -> None:
    """Find the best passive suspension network (springs, dampers, inerters) and its
    element values inside a large linear model, by the Location Matrix method."""


@main.command()
@click.argument("config", type=click.Path(path_type=Path))
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
@_guard
def check(config: Path, as_json: bool) -> None:
    """Validate CONFIG, load its models and print a summary."""
    from lmopt.config.load import load_config
    from lmopt.model.setup import check_summary, prepare
    from lmopt.optimise.run import build_all_terms

    setup = prepare(load_config(config))
    build_all_terms(setup)
    summary = check_summary(setup)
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
        lines.append(
            f"  {n['name']:<8} {n['expression']:<40} states/device {n['states_per_device']}, "
            f"total {n['total_states']}"
        )
        lines.append(f"  {'':<8} Y(s) = {n['admittance']}")
    vals = ", ".join(f"{k}={v:.4g}" for k, v in b["values"].items())
    lines.append(f"baseline    {b['network']} ({vals})")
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


@main.command()
@click.option(
    "--path",
    "paths",
    multiple=True,
    type=click.Path(path_type=Path),
    help="Folder of network files (repeatable); the shipped networks/ folder is always searched.",
)
@_guard
def networks(paths: tuple[Path, ...]) -> None:
    """List every network found, with its expression, elements and Y(s)."""
    from lmopt.config.load import shipped_networks_dir
    from lmopt.model.setup import network_catalogue

    for p in paths:
        if not p.is_dir():
            raise InputError("not a folder of network files", file=str(p), key="--path")
    cat = network_catalogue([*paths, shipped_networks_dir()])
    if not cat:
        raise InputError("no network files (*.yaml) found", key="--path")
    for net in cat.values():
        click.echo(f"{net.name}: {net.expression}")
        if net.description:
            click.echo(f"  {net.description}")
        for e in net.elements:
            click.echo(
                f"  {e.name:<6} {e.kind:<8} {e.value:10.4g} {e.unit:<5} "
                f"bounds [{e.lower:.4g}, {e.upper:.4g}]"
            )
        adm = net.rational()
        click.echo(f"  Y(s) = {adm}   (static stiffness {adm.static_stiffness:.4g} N/m)")
        click.echo(f"  source {net.source}")


@main.command()
@click.argument("configs", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option(
    "--output-dir",
    "-o",
    type=click.Path(path_type=Path),
    default=Path("results"),
    show_default=True,
    help="Folder for the results files (<config name>.h5).",
)
@click.option(
    "--jobs",
    "-j",
    type=click.IntRange(min=1),
    default=None,
    help="Networks optimised in parallel processes [default: the CPU count].",
)
@click.option("--quick", is_flag=True, help="Small budgets, for smoke runs.")
@click.option("--resume", is_flag=True, help="Skip networks already complete in the results file.")
@click.option("--overwrite", is_flag=True, help="Replace an existing results file.")
@click.option("--json", "as_json", is_flag=True, help="Print a machine-readable summary on stdout.")
@click.option(
    "--pareto",
    type=click.IntRange(min=2),
    default=None,
    help="Also sweep N weights between the config's two cost terms (e.g. comfort and wear) "
    "for one network; the front is stored with its results.",
)
@click.option(
    "--pareto-network",
    default=None,
    help="The network swept by --pareto [default: the first network of each config].",
)
@_guard
def optimise(
    configs: tuple[Path, ...],
    output_dir: Path,
    jobs: int | None,
    quick: bool,
    resume: bool,
    overwrite: bool,
    as_json: bool,
    pareto: int | None,
    pareto_network: str | None,
) -> None:
    """Optimise every network of each CONFIG and write one HDF5 results file per config.

    Exit status: 0 when every network finished (converged or budget spent), 1 when
    some network failed or found no stable design (the others are written), 2 for
    bad input.
    """
    import os
    import time

    from lmopt.optimise.run import check_results_file, run, validate

    if resume and overwrite:
        raise InputError("--resume and --overwrite exclude each other", key="--resume")
    if output_dir.exists() and not output_dir.is_dir():
        raise InputError(
            "is not a folder; expected the folder for the results files",
            file=str(output_dir),
            key="--output-dir",
        )
    jobs = jobs or os.cpu_count() or 1
    tty = sys.stderr.isatty()

    def log(msg: str) -> None:
        if tty:
            click.echo(f"  {msg}", err=True)
        else:
            stamp = time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime())
            click.echo(f"{stamp} lmopt: {msg}", err=True)

    if pareto_network is not None and pareto is None:
        raise InputError("--pareto-network needs --pareto N", key="--pareto-network")
    setups = validate(list(configs))
    sweeps = {}
    for setup in setups:
        if pareto is None:
            continue
        names = [n.name for n in setup.networks]
        target = pareto_network or names[0]
        if target not in names:
            raise InputError(
                f"network '{target}' is not among the config's networks {names}",
                file=str(setup.config.path),
                key="--pareto-network",
            )
        if len(setup.config.optimisation.costs) != 2:
            raise InputError(
                "--pareto needs exactly two cost terms (e.g. comfort and wear) under "
                f"'optimisation.cost'; the config has {len(setup.config.optimisation.costs)}",
                file=str(setup.config.path),
                key="optimisation.cost",
            )
        sweeps[setup.config.name] = (target, pareto)
    for setup in setups:  # every existing results file is checked before anything runs
        check_results_file(setup, output_dir, resume=resume, overwrite=overwrite)
    summaries = []
    for setup in setups:
        log(f"{setup.config.name}: {len(setup.networks)} networks, jobs {jobs}")
        summaries.append(
            run(
                setup,
                output_dir,
                jobs=jobs,
                quick=quick,
                resume=resume,
                overwrite=overwrite,
                log=log,
                pareto=sweeps.get(setup.config.name),
            )
        )
    ok = all(s.ok for s in summaries)
    if as_json:
        payload = [
            {
                "config": s.config,
                "results_file": s.results_file,
                "skipped": s.skipped,
                "networks": s.networks,
            }
            for s in summaries
        ]
        click.echo(json.dumps(json_safe({"ok": ok, "runs": payload}), indent=2))
    else:
        for s in summaries:
            click.echo(f"{s.config} -> {s.results_file}")
    sys.exit(0 if ok else EXIT_FAILED)


@main.command()
@click.argument("files", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option(
    "--format",
    "fmt",
    type=click.Choice(["table", "csv", "markdown", "json"]),
    default="table",
    show_default=True,
)
@_guard
def compare(files: tuple[Path, ...], fmt: str) -> None:
    """Rank the networks of one or more results FILES by cost."""
    from lmopt.io.results import read_results
    from lmopt.optimise.ranking import format_ranking, rank_records

    loaded = [read_results(f) for f in files]
    click.echo(format_ranking(rank_records(loaded), fmt), nl=False)
    for r in loaded:
        if r.incomplete:
            click.echo(
                f"note: {r.path}: incomplete networks not ranked: {', '.join(r.incomplete)}",
                err=True,
            )


@main.command()
@click.argument("name", type=click.Choice(["vehicle", "two_mass"]))
@click.argument("directory", type=click.Path(path_type=Path))
@click.option("--overwrite", is_flag=True, help="Replace files that already exist.")
@_guard
def example(name: str, directory: Path, overwrite: bool) -> None:
    """Write example NAME (exported matrices and a ready config) into DIRECTORY."""
    from lmopt.examples.writers import write_two_mass, write_vehicle

    writer = write_vehicle if name == "vehicle" else write_two_mass
    try:
        cfg = writer(directory, overwrite=overwrite)
    except FileExistsError as exc:
        raise InputError(
            "already exists; pass --overwrite to replace it", file=str(exc.args[0])
        ) from None
    except OSError as exc:
        raise InputError(f"cannot write the example: {exc.strerror}", file=str(directory)) from None
    click.echo(f"wrote {cfg}; run: lmopt optimise {cfg}")


@main.command()
@click.argument("export_a", type=click.Path(path_type=Path))
@click.argument("export_b", type=click.Path(path_type=Path))
@click.option("--value-a", type=float, required=True, help="The element's value in EXPORT_A.")
@click.option("--value-b", type=float, required=True, help="The element's value in EXPORT_B.")
@click.option(
    "--element",
    type=click.Choice(["spring", "damper", "inerter"]),
    default="spring",
    show_default=True,
    help="Which element changed (spring: K differs, damper: C, inerter: M).",
)
@click.option("--rank-tol", type=float, default=1e-6, show_default=True)
@click.option("--decomposition", type=click.Choice(["eig", "svd"]), default="eig")
@click.option("--expect-rank", type=int, default=None, help="Fail (exit 2) if the rank differs.")
@click.option(
    "--output",
    "-o",
    type=click.Path(path_type=Path),
    default=None,
    help="Write Lm and U to this .npz (or .mat) file.",
)
@_guard
def locate(
    export_a, export_b, value_a, value_b, element, rank_tol, decomposition, expect_rank, output
) -> None:
    """Recover the location matrix from two exports that differ only in one element value.

    Lm = (K_b - K_a) / (k_b - k_a) for a spring (C for a damper, M for an inerter),
    checked for symmetry and semi-definiteness and decomposed into U U^T.
    """
    from lmopt.model.setup import locate as do_locate

    out = do_locate(
        export_a,
        export_b,
        value_a,
        value_b,
        element=element,
        rank_tol=rank_tol,
        method=decomposition,
    )
    if expect_rank is not None and out["rank"] != expect_rank:
        ev = ", ".join(f"{v:.4g}" for v in out["eigenvalues"][: out["rank"] + 2])
        raise InputError(
            f"Lm has rank {out['rank']} but {expect_rank} devices were expected (largest "
            f"eigenvalues {ev}): the exports differ in more or fewer devices than expected",
            file=str(export_b),
            key="--expect-rank",
        )
    click.echo(
        f"Lm from {out['matrix']}: n = {out['Lm'].shape[0]}, rank r = {out['rank']} "
        f"(tolerance {rank_tol:g}), relative asymmetry {out['relative_asymmetry']:.2g}"
    )
    ev = ", ".join(f"{v:.6g}" for v in out["eigenvalues"][: max(out["rank"] + 2, 1)])
    click.echo(f"largest eigenvalues: {ev}")
    if output is not None:
        if output.suffix == ".mat":
            import scipy.io

            scipy.io.savemat(output, {"Lm": out["Lm"], "U": out["U"]})
        else:
            np.savez(output, Lm=out["Lm"], U=out["U"])
        click.echo(f"wrote Lm and U to {output}")


@main.command()
@click.argument("output", type=click.Path(path_type=Path))
@click.option(
    "--spectrum",
    type=click.Choice(["erri_b176", "fra"]),
    default="erri_b176",
    show_default=True,
    help="Alignment PSD: ERRI B176 (--level) or FRA (--track-class).",
)
@click.option("--level", type=click.Choice(["low", "high"]), default="low", show_default=True)
@click.option("--track-class", type=click.IntRange(1, 6), default=4, show_default=True)
@click.option(
    "--table",
    type=click.Path(path_type=Path),
    default=None,
    help="A PSD table CSV (wavenumber_rad_per_m, psd_m2_per_rad_per_m) instead.",
)
@click.option(
    "--length", "length_m", type=float, default=5000.0, show_default=True, help="Track length, m."
)
@click.option(
    "--dx", "dx_m", type=float, default=0.25, show_default=True, help="Sample spacing, m."
)
@click.option(
    "--wavelengths",
    nargs=2,
    type=float,
    default=(1.0, 300.0),
    show_default=True,
    help="Shortest and longest wavelength carried, m.",
)
@click.option("--seed", type=int, default=0, show_default=True)
@_guard
def track(output, spectrum, level, track_class, table, length_m, dx_m, wavelengths, seed) -> None:
    """Write a seeded synthetic track geometry OUTPUT (CSV: distance_m, alignment_m).

    The alignment has the chosen one-sided spatial PSD between the given
    wavelengths (random phases, exact band variance); use it as `track.geometry`.
    """
    import math

    from lmopt.railway import track as trk

    if table is not None:
        S = trk.psd_table(table)
    elif spectrum == "erri_b176":

        def S(om):
            return trk.erri_b176(om, level)
    else:

        def S(om):
            return trk.fra_alignment(om, track_class)

    lo, hi = sorted(wavelengths)
    if lo <= 0:
        raise InputError("wavelengths must be positive", key="--wavelengths")
    x, y = trk.synthesise_track(
        S, length_m, dx_m, seed, omega_min=2 * math.pi / hi, omega_max=2 * math.pi / lo
    )
    try:
        trk.write_track_csv(output, x, y)
    except OSError as exc:
        raise InputError(f"cannot write the track file: {exc.strerror}", file=str(output)) from None
    click.echo(
        f"wrote {output}: {x.size} samples over {length_m:g} m, alignment RMS "
        f"{1e3 * float(np.std(y)):.3f} mm (seed {seed})"
    )


if __name__ == "__main__":  # pragma: no cover
    main()
