"""``lmopt track``: write a seeded synthetic track geometry file."""

from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from lmopt.cli.options import EXIT_HELP, handle_errors, overwrite_option
from lmopt.io.tables import SPECTRA, write_synthetic_track
from lmopt.railway.track import ERRI_A, FRA_ALIGNMENT_AA_CM2


@click.command(epilog=EXIT_HELP)
@click.argument("output", type=click.Path(path_type=Path))
@click.option(
    "--spectrum",
    type=click.Choice(SPECTRA),
    default="erri_b176",
    show_default=True,
    help="Alignment PSD: ERRI B176 (--level) or FRA (--track-class).",
)
@click.option("--level", type=click.Choice(list(ERRI_A)), default="low", show_default=True)
@click.option(
    "--track-class",
    type=click.IntRange(min(FRA_ALIGNMENT_AA_CM2), max(FRA_ALIGNMENT_AA_CM2)),
    default=4,
    show_default=True,
)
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
    x, y = write_synthetic_track(
        output,
        spectrum=spectrum,
        level=level,
        track_class=track_class,
        table=table,
        length_m=length_m,
        dx_m=dx_m,
        wavelengths=wavelengths,
        seed=seed,
        overwrite=overwrite,
    )
    click.echo(
        f"wrote {output}: {x.size} samples over {length_m:g} m, alignment RMS "
        f"{1e3 * float(np.std(y)):.3f} mm (seed {seed})"
    )
