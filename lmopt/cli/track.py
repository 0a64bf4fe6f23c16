"""``lmopt track``: write a seeded synthetic track geometry file."""

from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from lmopt.cli.options import EXIT_HELP, handle_errors, overwrite_option
from lmopt.errors import InputError


@click.command(epilog=EXIT_HELP)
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
@overwrite_option
@handle_errors
def track(
    output, spectrum, level, track_class, table, length_m, dx_m, wavelengths, seed, overwrite
) -> None:
    """Write a seeded synthetic track geometry OUTPUT (CSV: distance_m, alignment_m).

    The alignment has the chosen one-sided spatial PSD between the given
    wavelengths (random phases, exact band variance); use it as `track.geometry`.
    """
    import math

    if output.exists() and not overwrite:
        raise InputError(
            "the file already exists; pass --overwrite to replace it", file=str(output)
        )
    if output.is_dir():
        raise InputError(
            "is a folder; expected the name of the CSV file to write", file=str(output)
        )

    from lmopt.io.tables import spatial_psd_table, write_track_csv
    from lmopt.railway import track as trk

    if table is not None:
        S = spatial_psd_table(table)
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
        write_track_csv(output, x, y)
    except OSError as exc:
        raise InputError(f"cannot write the track file: {exc.strerror}", file=str(output)) from None
    click.echo(
        f"wrote {output}: {x.size} samples over {length_m:g} m, alignment RMS "
        f"{1e3 * float(np.std(y)):.3f} mm (seed {seed})"
    )
