"""Two-column tables: PSD tables (by wavenumber or by frequency), track geometry, signals.

Units are in the names: :func:`spatial_psd_table` reads wavenumber (rad/m) and
m^2/(rad/m); :func:`frequency_psd_table` reads frequency (Hz) and a one-sided PSD
per Hz; :func:`signal_table` reads time (s) and a signal.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from lmopt.errors import InputError, shown
from lmopt.railway import track as trk
from lmopt.railway.track import PSD_COLUMNS, TRACK_COLUMNS, TabulatedPSD, check_track

SPECTRA = ("erri_b176", "fra")
"""The alignment spectra of :func:`write_synthetic_track`: ERRI B176 (by level) and FRA
(by track class)."""


def _read_lines(path: str | os.PathLike[str]) -> list[str]:
    try:
        return Path(path).read_text(encoding="utf-8").splitlines()
    except FileNotFoundError:
        raise InputError("the file does not exist", file=str(path)) from None
    except IsADirectoryError:
        raise InputError("this is a directory, not a CSV file", file=str(path)) from None
    except UnicodeDecodeError:
        raise InputError("the file is not UTF-8 text", file=str(path)) from None
    except OSError as exc:
        raise InputError(f"the file cannot be read: {exc.strerror}", file=str(path)) from None


def _read_two_columns(
    path: str | os.PathLike[str],
    columns: tuple[str, str],
    *,
    header_required: bool,
    any_names: bool = False,
) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Two finite float columns from a CSV file, with the line number of each row.

    Blank lines and lines starting with ``#`` are skipped. The first other
    line is the header ``columns[0],columns[1]`` (names compared after
    stripping, case-insensitively); it may be omitted unless ``header_required``.
    With ``any_names`` a header of any two names is accepted. Fields are separated
    by commas or white space.
    """
    file = str(path)
    names = ",".join(columns)
    first, second, line_numbers = [], [], []
    seen_first = False
    for number, raw in enumerate(_read_lines(path), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        fields = [f for f in re.split(r"[,\s]+", line) if f]
        if not seen_first:
            seen_first = True
            try:
                [float(f) for f in fields]
                numeric = True
            except ValueError:
                numeric = False
            if not numeric:
                if any_names and len(fields) == 2:
                    continue
                if [f.lower() for f in fields] != list(columns):
                    raise InputError(
                        f"line {number}: the header is '{line}', expected the columns '{names}'",
                        file=file,
                    )
                continue
            if header_required:
                raise InputError(
                    f"line {number}: the first line must be the header '{names}'", file=file
                )
        if len(fields) != 2:
            raise InputError(
                f"line {number}: expected 2 comma-separated values ({names}), found {len(fields)}",
                file=file,
            )
        values = []
        for name, text in zip(columns, fields, strict=True):
            try:
                value = float(text)
            except ValueError:
                raise InputError(
                    f"line {number}: {name} '{text}' is not a number", file=file
                ) from None
            if not math.isfinite(value):
                raise InputError(f"line {number}: {name} '{text}' is not finite", file=file)
            values.append(value)
        first.append(values[0])
        second.append(values[1])
        line_numbers.append(number)
    if not seen_first:
        raise InputError(f"the file is empty; expected the columns '{names}'", file=file)
    if len(first) < 2:
        raise InputError(f"at least two data rows are needed, found {len(first)}", file=file)
    return np.array(first), np.array(second), line_numbers


def _check_increasing(values: np.ndarray, lines: list[int], name: str, file: str) -> None:
    bad = np.flatnonzero(np.diff(values) <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise InputError(
            f"line {lines[i]}: {name} {shown(values[i])} does not increase "
            f"(previous row, line {lines[i - 1]}: {shown(values[i - 1])})",
            file=file,
        )


def spatial_psd_table(path: str | os.PathLike[str]) -> TabulatedPSD:
    """Read a tabulated one-sided spatial PSD from a two-column CSV file.

    Columns ``wavenumber_rad_per_m,psd_m2_per_rad_per_m`` (wavenumber in rad/m,
    PSD in m^2/(rad/m)); the header line is optional (if present it must name
    exactly these columns, which guards against cycles/m or wavelength data).
    Blank lines and ``#`` comment lines are ignored. Between rows the PSD is
    interpolated linearly in ``(log Omega, log S)``, i.e. as a power law.

    Parameters
    ----------
    path:
        The CSV file.

    Returns
    -------
    TabulatedPSD
        Callable spectrum, defined on the tabulated wavenumber range.

    Raises
    ------
    InputError
        Naming the file and line: missing or unreadable file, wrong header or
        number of columns, non-numeric, NaN or infinite values, fewer than two
        rows, wavenumbers not strictly increasing or not positive, PSD values
        not positive.
    """
    file = str(path)
    omega, psd, lines = _read_two_columns(path, PSD_COLUMNS, header_required=False)
    for i in range(omega.size):
        if omega[i] <= 0:
            raise InputError(
                f"line {lines[i]}: wavenumber_rad_per_m {shown(omega[i])} must be positive",
                file=file,
            )
        if psd[i] <= 0:
            raise InputError(
                f"line {lines[i]}: psd_m2_per_rad_per_m {shown(psd[i])} must be positive "
                "(negative or zero values have no logarithm for log-log interpolation)",
                file=file,
            )
    _check_increasing(omega, lines, "wavenumber_rad_per_m", file)
    return TabulatedPSD(omega=omega, psd=psd, source=file)


def write_track_csv(path: str | os.PathLike[str], x: ArrayLike, y: ArrayLike) -> None:
    """Write a track to CSV with header ``distance_m,alignment_m``.

    Values are written with 17 significant digits, so :func:`read_track_csv`
    returns exactly the same floats.

    Parameters
    ----------
    path:
        Output file (overwritten).
    x:
        Distance along the track, m, strictly increasing, 1-D.
    y:
        Lateral alignment, m, same length as ``x``.

    Raises
    ------
    ValueError
        If the arrays are not 1-D, of equal length (>= 2), finite, with ``x``
        strictly increasing.
    """
    x, y = check_track(x, y)
    rows = [",".join(TRACK_COLUMNS)]
    rows.extend(f"{xi:.17g},{yi:.17g}" for xi, yi in zip(x.tolist(), y.tolist(), strict=True))
    Path(path).write_text("\n".join(rows) + "\n", encoding="utf-8")


def write_synthetic_track(
    output: Path,
    *,
    spectrum: str = "erri_b176",
    level: str = "low",
    track_class: int = 4,
    table: Path | None = None,
    length_m: float = 5000.0,
    dx_m: float = 0.25,
    wavelengths: tuple[float, float] = (1.0, 300.0),
    seed: int = 0,
    overwrite: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Write a seeded synthetic track geometry (``lmopt track``) and return it as ``(x, y)``.

    The alignment has the one-sided spatial PSD ``spectrum`` (one of :data:`SPECTRA`,
    at ``level`` or ``track_class``), or that of the PSD ``table``, between the given
    wavelengths (m), by :func:`lmopt.railway.track.synthesise_track`.

    Raises
    ------
    InputError
        ``output`` exists (without ``overwrite``) or is a folder, the wavelengths are not
        positive, the table is bad, or the file cannot be written.
    """
    if output.exists() and not overwrite:
        raise InputError(
            "the file already exists; pass --overwrite to replace it", file=str(output)
        )
    if output.is_dir():
        raise InputError(
            "is a folder; expected the name of the CSV file to write", file=str(output)
        )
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
    return x, y


def read_track_csv(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """Read a track written by :func:`write_track_csv` (or by hand).

    Parameters
    ----------
    path:
        CSV file whose first (non-blank, non-``#``) line is ``distance_m,alignment_m``,
        followed by rows of two numbers.

    Returns
    -------
    x, y : numpy.ndarray
        Distance (m, strictly increasing) and lateral alignment (m).

    Raises
    ------
    InputError
        Naming the file and line: missing file, missing or wrong header,
        wrong number of columns, non-numeric, NaN or infinite values, fewer
        than two rows, distance not strictly increasing.
    """
    x, y, lines = _read_two_columns(path, TRACK_COLUMNS, header_required=True)
    _check_increasing(x, lines, "distance_m", str(path))
    return x, y


_BINARY = (".npy", ".npz", ".mat")


def _table(path: Path, key: str, columns: tuple[str, str]) -> np.ndarray:
    """A two-column table: text (CSV, one optional header line of names) or .npy/.npz/.mat."""
    if Path(path).suffix.lower() in _BINARY:
        from lmopt.io.matrices import read_matrix

        return read_matrix(path, None, key=key)
    try:
        a, b, _ = _read_two_columns(path, columns, header_required=False, any_names=True)
    except InputError as exc:
        raise exc.located(key=key) from None
    return np.column_stack([a, b])


def frequency_psd_table(path: Path, key: str, f: np.ndarray) -> np.ndarray:
    """A one-sided PSD table (``f_hz, psd``) interpolated log-log at ``f`` (Hz)."""
    tab = _table(path, key, ("f_hz", "psd"))
    if tab.shape[1] != 2 or tab.shape[0] < 2:
        raise InputError("expected two columns: f_hz, psd", file=str(path), key=key)
    fh, S = tab[:, 0], tab[:, 1]
    if np.any(np.diff(fh) <= 0) or np.any(fh <= 0) or np.any(S < 0):
        raise InputError(
            "expected increasing positive frequencies and non-negative PSD values",
            file=str(path),
            key=key,
        )
    if f[0] < fh[0] or f[-1] > fh[-1]:
        raise InputError(
            f"the table covers {fh[0]:g}-{fh[-1]:g} Hz but the cost needs {f[0]:g}-{f[-1]:g} Hz",
            file=str(path),
            key=key,
        )
    return np.exp(np.interp(np.log(f), np.log(fh), np.log(np.maximum(S, 1e-300))))


def signal_table(path: Path, key: str) -> tuple[np.ndarray, np.ndarray]:
    """A signal table (``t_s, u``): times (s) and values."""
    tab = _table(path, key, ("t_s", "u"))
    if tab.shape[1] != 2 or tab.shape[0] < 2 or np.any(np.diff(tab[:, 0]) <= 0):
        raise InputError(
            "expected two columns t_s, u with increasing times", file=str(path), key=key
        )
    return tab[:, 0], tab[:, 1]
