"""``lmopt locate``: recover Lm (and U) from two exports differing in one element."""

from __future__ import annotations

from pathlib import Path

import click

from lmopt.cli.options import EXIT_HELP, handle_errors, output_option
from lmopt.dynamics.location import DECOMPOSITIONS, DEFAULT_RANK_TOL
from lmopt.errors import InputError
from lmopt.model.locate import LOCATE_MATRIX


@click.command(epilog=EXIT_HELP)
@click.argument("export_a", type=click.Path(path_type=Path))
@click.argument("export_b", type=click.Path(path_type=Path))
@click.option("--value-a", type=float, required=True, help="The element's value in EXPORT_A.")
@click.option("--value-b", type=float, required=True, help="The element's value in EXPORT_B.")
@click.option(
    "--element",
    type=click.Choice(list(LOCATE_MATRIX)),
    default="spring",
    show_default=True,
    help="Which element changed (spring: K differs, damper: C, inerter: M).",
)
@click.option(
    "--rank-tol",
    type=click.FloatRange(min=0.0, min_open=True),
    default=DEFAULT_RANK_TOL,
    show_default=True,
    help="Relative tolerance for the rank of Lm: eigenvalues (or singular values) below "
    "rank_tol times the largest are taken as zero (as location.rank_tol in a config).",
)
@click.option(
    "--decomposition",
    type=click.Choice(DECOMPOSITIONS),
    default="eig",
    show_default=True,
    help="How Lm is split into U U^T: symmetric eigendecomposition (eig) or SVD (svd), "
    "as location.decomposition in a config.",
)
@click.option("--expect-rank", type=int, default=None, help="Fail (exit 2) if the rank differs.")
@output_option()
@handle_errors
def locate(
    export_a, export_b, value_a, value_b, element, rank_tol, decomposition, expect_rank, output
) -> None:
    """Recover the location matrix from two exports that differ only in one element value.

    Lm = (K_b - K_a) / (k_b - k_a) for a spring (C for a damper, M for an inerter),
    checked for symmetry and semi-definiteness and decomposed into U U^T; with
    --output, Lm and U are written to that .npz (or .mat) file.
    """
    from lmopt.model.locate import locate as do_locate
    from lmopt.model.locate import write_location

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
        write_location(output, out)
        click.echo(f"wrote Lm and U to {output}")
