"""Tests for lmopt.io.matrices: reading exported matrices and checking models."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest
import scipy.io
import scipy.sparse
from matlab_v73 import write_mat73

from lmopt.errors import InputError
from lmopt.io.matrices import read_matrix, read_names
from lmopt.model.exported import ExportedModel, dof_index, input_index, make_model

# Non-symmetric on purpose, so that a missing transpose is caught.
# M is deliberately non-symmetric (so a transposed read is caught): models built from it
# pass mass_matrix="general"
M = np.array([[1000.0, 2.0, 0.5], [3.0, 800.0, 7.0], [11.0, 13.0, 1200.0]])
C = np.array([[5.0e3, -1.0e3, 0.0], [2.5e2, 4.0e3, -7.0e2], [0.0, 3.0e2, 6.0e3]])
K = np.array([[1.0e6, -2.0e5, 1.0e4], [-3.0e5, 2.0e6, -4.0e5], [5.0e3, -6.0e5, 3.0e6]])
B = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
MATRICES = {"M": M, "C": C, "K": K, "B": B}
DOFS = ["body_bounce", "body_pitch", "bogie_yaw"]
INPUTS = ["track_left", "track_right"]


def assert_error(excinfo: pytest.ExceptionInfo[InputError], path: Path | None, key: str, *words):
    """The error names the file and the key, and mentions each of ``words``."""
    err = excinfo.value
    text = str(err)
    if path is not None:
        assert path.name in text
        assert err.file is not None and Path(err.file).name == path.name
    assert key in text
    assert err.key == key
    for word in words:
        assert word.lower() in text.lower(), (word, text)
    assert "\n" not in text and "Traceback" not in text


# ---------------------------------------------------------------------------------------------
# writers for every format
# ---------------------------------------------------------------------------------------------


def write_text(path: Path, arr: np.ndarray, sep: str) -> Path:
    lines = ["# exported matrix", "# second comment line", ""]
    lines += [sep.join(repr(float(x)) for x in row) for row in arr]
    path.write_text("\n".join(lines) + "\n")
    return path


def write_all(
    tmp_path: Path, name: str, arr: np.ndarray, *, text: bool = True
) -> dict[str, tuple[Path, str | None]]:
    """``arr`` in every supported format (binary ones only unless ``text``): label -> (path,
    variable)."""
    out: dict[str, tuple[Path, str | None]] = {}
    p = tmp_path / f"{name}_v5.mat"
    scipy.io.savemat(p, {name: arr, "other": np.eye(2)})
    out["mat v5"] = (p, name)
    p = tmp_path / f"{name}_v73.mat"
    write_mat73(p, **{name: arr, "other": np.eye(2)})
    out["mat v7.3"] = (p, name)
    p = tmp_path / f"{name}.npz"
    np.savez(p, **{name: arr, "other": np.eye(2)})
    out["npz"] = (p, name)
    p = tmp_path / f"{name}.npy"
    np.save(p, arr)
    out["npy"] = (p, None)
    if not text:
        return out
    out["csv comma"] = (write_text(tmp_path / f"{name}.csv", arr, ","), None)
    out["txt whitespace"] = (write_text(tmp_path / f"{name}.txt", arr, "  "), None)
    out["csv semicolon"] = (write_text(tmp_path / f"{name}_semi.csv", arr, ";"), None)
    out["dat tab"] = (write_text(tmp_path / f"{name}.dat", arr, "\t"), None)
    return out


@pytest.mark.parametrize("name", ["M", "C", "K", "B"])
def test_every_format_reads_back_equal(tmp_path: Path, name: str) -> None:
    arr = MATRICES[name]
    for label, (path, variable) in write_all(tmp_path, name, arr).items():
        got = read_matrix(path, variable, key=f"model.{name}")
        assert got.dtype == np.float64, label
        assert got.flags.c_contiguous, label
        assert got.shape == arr.shape, label
        np.testing.assert_array_equal(got, arr, err_msg=label)


def test_mat73_is_stored_transposed_like_matlab(tmp_path: Path) -> None:
    p = tmp_path / "model.mat"
    write_mat73(p, B=B, M=M)
    with p.open("rb") as fh:
        head = fh.read(520)
    assert head.startswith(b"MATLAB 7.3 MAT-file")
    assert head[512:520] == b"\x89HDF\r\n\x1a\n"
    assert h5py.is_hdf5(p)
    with h5py.File(p, "r") as f:
        assert f["B"].shape == (2, 3)  # MATLAB's 3 x 2, column-major
        np.testing.assert_array_equal(f["B"][()], B.T)
        assert f["M"].attrs["MATLAB_class"] == b"double"
    with pytest.raises(NotImplementedError):
        scipy.io.loadmat(p)  # scipy recognises the header as v7.3
    np.testing.assert_array_equal(read_matrix(p, "B", key="model.B"), B)
    np.testing.assert_array_equal(read_matrix(p, "M", key="model.M"), M)


def test_single_variable_file_needs_no_variable(tmp_path: Path) -> None:
    p5, p73, pz = tmp_path / "a.mat", tmp_path / "b.mat", tmp_path / "c.npz"
    scipy.io.savemat(p5, {"Kmat": K})
    write_mat73(p73, Kmat=K)
    np.savez(pz, Kmat=K)
    for p in (p5, p73, pz):
        np.testing.assert_array_equal(read_matrix(p, key="model.K"), K)


def test_variable_is_ignored_for_npy_and_text(tmp_path: Path) -> None:
    p = tmp_path / "k.npy"
    np.save(p, K)
    np.testing.assert_array_equal(read_matrix(p, "whatever", key="model.K"), K)
    t = write_text(tmp_path / "k.csv", K, ",")
    np.testing.assert_array_equal(read_matrix(t, "whatever", key="model.K"), K)


def test_vector_becomes_column(tmp_path: Path) -> None:
    b = np.array([1.0, 2.0, 3.0])
    p = tmp_path / "b.npy"
    np.save(p, b)
    assert read_matrix(p, key="model.B").shape == (3, 1)
    t = tmp_path / "b.txt"
    t.write_text("1\n2\n3\n")
    assert read_matrix(t, key="model.B").shape == (3, 1)
    h = tmp_path / "b.mat"
    write_mat73(h, b=b)
    np.testing.assert_array_equal(read_matrix(h, key="model.B"), b.reshape(3, 1))


def test_sparse_mat_files_are_densified(tmp_path: Path) -> None:
    sparse = scipy.sparse.csc_matrix(np.array([[0.0, 2.0], [3.0, 0.0], [0.0, 4.0]]))
    p5, p73 = tmp_path / "s5.mat", tmp_path / "s73.mat"
    scipy.io.savemat(p5, {"S": sparse})
    write_mat73(p73, S=sparse, Z=scipy.sparse.csc_matrix((2, 3)))
    for p in (p5, p73):
        got = read_matrix(p, "S", key="model.K")
        assert isinstance(got, np.ndarray)
        np.testing.assert_array_equal(got, sparse.toarray())
    np.testing.assert_array_equal(read_matrix(p73, "Z", key="model.K"), np.zeros((2, 3)))


def test_struct_fields_with_dots(tmp_path: Path) -> None:
    p = tmp_path / "sys.mat"
    scipy.io.savemat(p, {"sys": {"M": M, "K": K}})
    np.testing.assert_array_equal(read_matrix(p, "sys.K", key="model.K"), K)
    with pytest.raises(InputError) as excinfo:
        read_matrix(p, "sys.Kk", key="model.K")
    assert_error(excinfo, p, "model.K", "'Kk'", "did you mean 'K'")


def test_text_details(tmp_path: Path) -> None:
    p = tmp_path / "m.csv"
    p.write_text("\ufeff# header\r\n1.0D+03, 2 ,3,\r\n4, 5, 6e-1,\r\n\r\n")  # BOM, CRLF, Fortran
    np.testing.assert_array_equal(
        read_matrix(p, key="model.M"), [[1000.0, 2.0, 3.0], [4.0, 5.0, 0.6]]
    )
    one = tmp_path / "one.txt"
    one.write_text("42\n")
    assert read_matrix(one, key="model.M").shape == (1, 1)


# ---------------------------------------------------------------------------------------------
# names
# ---------------------------------------------------------------------------------------------


def test_names_round_trip(tmp_path: Path) -> None:
    files: list[tuple[Path, str | None]] = []
    p = tmp_path / "lines.txt"
    p.write_text("# DOF names\n" + "\n".join(DOFS) + "\n\n")
    files.append((p, None))
    p = tmp_path / "row.csv"
    p.write_text(",".join(DOFS) + "\n")
    files.append((p, None))
    p = tmp_path / "col.csv"
    p.write_text("\n".join(f'"{d}",' for d in DOFS) + "\n")
    files.append((p, None))
    p = tmp_path / "cell_v5.mat"
    scipy.io.savemat(p, {"dofs": np.array(DOFS, dtype=object).reshape(-1, 1), "M": M})
    files.append((p, "dofs"))
    p = tmp_path / "char_v5.mat"
    scipy.io.savemat(p, {"dofs": np.array(DOFS)})  # char matrix, rows padded with blanks
    files.append((p, "dofs"))
    p = tmp_path / "cell_v73.mat"
    write_mat73(p, dofs=DOFS, M=M)
    files.append((p, "dofs"))
    p = tmp_path / "names.npz"
    np.savez(p, dofs=np.array(DOFS), M=M)
    files.append((p, "dofs"))
    for path, variable in files:
        assert read_names(path, variable, key="model.dof_names") == DOFS, path.name


def test_mat73_char_matrix_names(tmp_path: Path) -> None:
    p = tmp_path / "char73.mat"
    width = max(map(len, DOFS))
    rows = np.array([[ord(c) for c in d.ljust(width)] for d in DOFS], dtype=np.uint16)
    with h5py.File(p, "w", userblock_size=512) as f:
        ds = f.create_dataset("dofs", data=rows.T)  # MATLAB char matrix, transposed
        ds.attrs.create("MATLAB_class", np.bytes_("char"))
        ds.attrs.create("MATLAB_int_decode", np.int32(2))
    assert read_names(p, key="model.dof_names") == DOFS
    write_mat73(p, one="bogie_yaw")
    assert read_names(p, key="model.dof_names") == ["bogie_yaw"]


def test_names_errors(tmp_path: Path) -> None:
    p = tmp_path / "n.mat"
    write_mat73(p, dofs=["a", "", "c"], M=M)
    with pytest.raises(InputError) as excinfo:
        read_names(p, "dofs", key="model.dof_names")
    assert_error(excinfo, p, "model.dof_names", "empty")
    with pytest.raises(InputError) as excinfo:
        read_names(p, "M", key="model.dof_names")
    assert_error(excinfo, p, "model.dof_names", "not text")
    t = tmp_path / "table.csv"
    t.write_text("a,b\nc,d\n")
    with pytest.raises(InputError) as excinfo:
        read_names(t, key="model.dof_names")
    assert_error(excinfo, t, "model.dof_names", "one name per line")


# ---------------------------------------------------------------------------------------------
# read errors
# ---------------------------------------------------------------------------------------------


def test_missing_file(tmp_path: Path) -> None:
    p = tmp_path / "nope.mat"
    with pytest.raises(InputError) as excinfo:
        read_matrix(p, "M", key="model.M")
    assert_error(excinfo, p, "model.M", "does not exist")


def test_directory_is_not_a_file(tmp_path: Path) -> None:
    d = tmp_path / "dir.csv"
    d.mkdir()
    with pytest.raises(InputError) as excinfo:
        read_matrix(d, key="model.M")
    assert_error(excinfo, d, "model.M", "not a regular file")


def test_unknown_extension_lists_supported(tmp_path: Path) -> None:
    p = tmp_path / "model.xlsx"
    p.write_bytes(b"PK")
    with pytest.raises(InputError) as excinfo:
        read_matrix(p, "M", key="model.M")
    assert_error(excinfo, p, "model.M", ".xlsx", ".mat", ".npz", ".npy", ".csv", ".txt", ".dat")


@pytest.mark.parametrize(
    ("name", "content", "word"),
    [
        ("bad.mat", b"this is not a MAT file at all" * 10, "could not be read as a MATLAB"),
        (
            "bad73.mat",
            b"MATLAB 7.3 MAT-file".ljust(124, b" ") + b"\x00\x02IM" + b"\x00" * 400,
            "corrupt",
        ),
        ("bad.npz", b"not a zip archive", "not a NumPy file"),
        ("bad.npy", b"\x93NUMPY garbage", "could not be read as a NumPy"),
        ("trunc.npz", b"PK\x03\x04 truncated", "could not be read as a NumPy"),
    ],
)
def test_corrupt_files(tmp_path: Path, name: str, content: bytes, word: str) -> None:
    p = tmp_path / name
    p.write_bytes(content)
    with pytest.raises(InputError) as excinfo:
        read_matrix(p, "M", key="model.M")
    assert_error(excinfo, p, "model.M", word)


def test_truncated_hdf5(tmp_path: Path) -> None:
    p = tmp_path / "trunc.mat"
    write_mat73(p, M=np.ones((50, 50)))
    data = p.read_bytes()
    p.write_bytes(data[: len(data) // 2])
    with pytest.raises(InputError) as excinfo:
        read_matrix(p, "M", key="model.M")
    assert_error(excinfo, p, "model.M")


def test_binary_text_file(tmp_path: Path) -> None:
    p = tmp_path / "bin.txt"
    p.write_bytes(b"\x00\x01\x02\x03")
    with pytest.raises(InputError) as excinfo:
        read_matrix(p, key="model.M")
    assert_error(excinfo, p, "model.M", "binary")


@pytest.mark.parametrize("kind", ["mat v5", "mat v7.3", "npz"])
def test_variable_not_found_lists_and_suggests(tmp_path: Path, kind: str) -> None:
    path, _ = write_all(tmp_path, "Mass", M)[kind]
    with pytest.raises(InputError) as excinfo:
        read_matrix(path, "mass_", key="model.M")
    assert_error(excinfo, path, "model.M", "'mass_' not found", "'other'", "did you mean 'Mass'")


@pytest.mark.parametrize("kind", ["mat v5", "mat v7.3", "npz"])
def test_several_variables_need_a_name(tmp_path: Path, kind: str) -> None:
    path, _ = write_all(tmp_path, "Mass", M)[kind]
    with pytest.raises(InputError) as excinfo:
        read_matrix(path, key="model.M")
    assert_error(excinfo, path, "model.M", "2 variables", "'Mass'", "'other'")


def test_non_numeric_text_gives_line(tmp_path: Path) -> None:
    p = tmp_path / "m.csv"
    p.write_text("# comment\n1,2,3\n4,five,6\n7,8,9\n")
    with pytest.raises(InputError) as excinfo:
        read_matrix(p, key="model.M")
    assert_error(excinfo, p, "model.M", "line 3", "'five'", "not a number")


def test_header_row_hint(tmp_path: Path) -> None:
    p = tmp_path / "m.csv"
    p.write_text("x,y\n1,2\n")
    with pytest.raises(InputError) as excinfo:
        read_matrix(p, key="model.M")
    assert_error(excinfo, p, "model.M", "line 1", "'#'")


def test_decimal_comma_hint(tmp_path: Path) -> None:
    p = tmp_path / "m.csv"
    p.write_text("1,5;2,0\n3,0;4,0\n")
    with pytest.raises(InputError) as excinfo:
        read_matrix(p, key="model.M")
    assert_error(excinfo, p, "model.M", "line 1", "decimal comma")


def test_ragged_rows(tmp_path: Path) -> None:
    p = tmp_path / "m.txt"
    p.write_text("1 2 3\n4 5 6\n7 8\n")
    with pytest.raises(InputError) as excinfo:
        read_matrix(p, key="model.K")
    assert_error(excinfo, p, "model.K", "line 3", "2 values", "3", "ragged")


def test_empty_text_file(tmp_path: Path) -> None:
    p = tmp_path / "m.txt"
    p.write_text("# nothing here\n\n")
    with pytest.raises(InputError) as excinfo:
        read_matrix(p, key="model.K")
    assert_error(excinfo, p, "model.K", "no numbers")


def test_complex_text(tmp_path: Path) -> None:
    p = tmp_path / "m.txt"
    p.write_text("1 2+3j\n")
    with pytest.raises(InputError) as excinfo:
        read_matrix(p, key="model.C")
    assert_error(excinfo, p, "model.C", "line 1", "complex")


@pytest.mark.parametrize("kind", ["mat v5", "mat v7.3", "npz", "npy"])
def test_complex_binary_files(tmp_path: Path, kind: str) -> None:
    path, variable = write_all(tmp_path, "C", C + 1j, text=False)[kind]
    with pytest.raises(InputError) as excinfo:
        read_matrix(path, variable, key="model.C")
    assert_error(excinfo, path, "model.C", "complex", "expected a real matrix")


def test_complex_sparse_v73(tmp_path: Path) -> None:
    p = tmp_path / "cs.mat"
    with h5py.File(p, "w", userblock_size=512) as f:
        g = f.create_group("S")
        g.attrs.create("MATLAB_class", np.bytes_("double"))
        g.attrs.create("MATLAB_sparse", np.uint64(2))
        data = np.array([(1.0, 2.0)], dtype=[("real", "f8"), ("imag", "f8")])
        g.create_dataset("data", data=data)
        g.create_dataset("ir", data=np.array([0], dtype=np.uint64))
        g.create_dataset("jc", data=np.array([0, 1, 1], dtype=np.uint64))
    with pytest.raises(InputError) as excinfo:
        read_matrix(p, key="model.C")
    assert_error(excinfo, p, "model.C", "complex")


def test_scalar_and_text_and_3d_rejected(tmp_path: Path) -> None:
    p = tmp_path / "x.npz"
    np.savez(p, s=np.float64(3.0), t=np.array(["a", "b"]), cube=np.zeros((2, 2, 2)))
    for variable, word in [("s", "scalar"), ("t", "text"), ("cube", "3-D")]:
        with pytest.raises(InputError) as excinfo:
            read_matrix(p, variable, key="model.K")
        assert_error(excinfo, p, "model.K", word)
    h = tmp_path / "x.mat"
    write_mat73(h, names=["a", "b"], text="abc", empty=np.zeros((0, 3)))
    for variable, word in [("names", "cell"), ("text", "text"), ("empty", "empty")]:
        with pytest.raises(InputError) as excinfo:
            read_matrix(h, variable, key="model.K")
        assert_error(excinfo, h, "model.K", word)


def test_pickled_npy_rejected(tmp_path: Path) -> None:
    p = tmp_path / "obj.npy"
    np.save(p, np.array([{"a": 1}], dtype=object), allow_pickle=True)
    with pytest.raises(InputError) as excinfo:
        read_matrix(p, key="model.K")
    assert_error(excinfo, p, "model.K", "pickled")


# ---------------------------------------------------------------------------------------------
# make_model
# ---------------------------------------------------------------------------------------------


def test_make_model_defaults_and_read_only() -> None:
    model = make_model(M.tolist(), C, K, B, source="bogie.mat", mass_matrix="general")
    assert isinstance(model, ExportedModel)
    assert model.n == 3 and model.n_inputs == 2
    assert model.dof_names == ("dof1", "dof2", "dof3")
    assert model.input_names == ("u1", "u2")
    assert model.source == "bogie.mat"
    for arr, ref in [(model.M, M), (model.C, C), (model.K, K), (model.B, B)]:
        assert arr.dtype == np.float64 and arr.flags.c_contiguous
        assert not arr.flags.writeable
        np.testing.assert_array_equal(arr, ref)
    with pytest.raises(ValueError):
        model.K[0, 0] = 1.0
    assert "n=3" in repr(model)


def test_make_model_copies_inputs() -> None:
    k = K.copy()
    model = make_model(M, C, k, B, mass_matrix="general")
    k[0, 0] = -1.0
    assert model.K[0, 0] == K[0, 0]
    assert k.flags.writeable


def test_vector_b_becomes_column() -> None:
    model = make_model(M, C, K, np.array([1.0, 0.0, 0.0]), mass_matrix="general")
    assert model.B.shape == (3, 1)
    assert model.input_names == ("u1",)


def test_nonsymmetric_c_and_singular_k_accepted() -> None:
    k_rigid = np.array([[1.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]]) * 1e6
    assert abs(np.linalg.det(k_rigid)) < 1e-3  # rigid-body mode
    assert not np.allclose(C, C.T)
    model = make_model(M, C, k_rigid, B, dof_names=DOFS, input_names=INPUTS, mass_matrix="general")
    assert model.dof_names == tuple(DOFS)
    np.testing.assert_array_equal(model.C, C)


FILES = {r: f"/data/{r.lower()}_export.mat" for r in "MCKB"}
KEYS = {r: f"model.{r}" for r in "MCKB"}


def make(**overrides):
    args = dict(MATRICES)
    args.update(overrides)
    return make_model(
        args["M"],
        args["C"],
        args["K"],
        args["B"],
        files=FILES,
        keys=KEYS,
        dof_names=DOFS,
        mass_matrix="general",
    )


def assert_model_error(excinfo, role: str, *words: str) -> None:
    assert_error(excinfo, Path(FILES[role]), KEYS[role], *words)


@pytest.mark.parametrize("role", ["M", "C", "K"])
def test_non_square_rejected(role: str) -> None:
    with pytest.raises(InputError) as excinfo:
        make(**{role: np.ones((3, 2))})
    assert_model_error(excinfo, role, "3 x 2", "square")


@pytest.mark.parametrize("role", ["C", "K"])
def test_size_mismatch_rejected(role: str) -> None:
    with pytest.raises(InputError) as excinfo:
        make(**{role: np.eye(4)})
    assert_model_error(excinfo, role, "4 x 4", "3 x 3", "same size")


def test_b_rows_mismatch() -> None:
    with pytest.raises(InputError) as excinfo:
        make(B=np.ones((4, 2)))
    assert_model_error(excinfo, "B", "4 rows", "3 DOFs")


def test_non_numeric_matrix_rejected() -> None:
    with pytest.raises(InputError) as excinfo:
        make(K=[["a", "b"], ["c", "d"]])
    assert_model_error(excinfo, "K", "text")
    with pytest.raises(InputError) as excinfo:
        make(C=C + 0j)
    assert_model_error(excinfo, "C", "complex")


@pytest.mark.parametrize("role", ["M", "C", "K", "B"])
@pytest.mark.parametrize(("bad", "word"), [(np.nan, "NaN"), (np.inf, "inf"), (-np.inf, "-inf")])
def test_non_finite_rejected_with_position(role: str, bad: float, word: str) -> None:
    arr = MATRICES[role].copy()
    arr[1, 1] = bad
    arr[2, 0] = np.nan
    with pytest.raises(InputError) as excinfo:
        make(**{role: arr})
    assert_model_error(excinfo, role, "2 non-finite entries", f"{word} at row 2, column 2")


def test_singular_mass_names_the_dof() -> None:
    m = M.copy()
    m[2, :] = 0.0
    with pytest.raises(InputError) as excinfo:
        make(M=m)
    assert_model_error(excinfo, "M", "singular", "condition number", "DOF 3", "'bogie_yaw'", "row")


def test_singular_diagonal_mass() -> None:
    with pytest.raises(InputError) as excinfo:
        make(M=np.diag([1000.0, 0.0, 500.0]))
    assert_model_error(excinfo, "M", "condition number infinite", "DOF 2", "'body_pitch'")


def test_nearly_singular_mass_without_zero_row() -> None:
    m = np.array([[1.0, 1.0, 0.0], [1.0, 1.0 + 1e-15, 0.0], [0.0, 0.0, 1.0]])
    with pytest.raises(InputError) as excinfo:
        make(M=m)
    assert_model_error(excinfo, "M", "singular", "condition number")
    assert "all-zero" not in str(excinfo.value)


def test_badly_scaled_but_regular_mass_accepted() -> None:
    model = make(M=np.diag([2.0e4, 1.5e4, 0.5]))  # kg, kg, kg m^2
    assert model.n == 3


def test_empty_model_rejected() -> None:
    with pytest.raises(InputError) as excinfo:
        make_model(np.zeros((0, 0)), np.zeros((0, 0)), np.zeros((0, 0)), np.zeros((0, 1)))
    assert_error(excinfo, None, "M", "empty")


def test_names_validated() -> None:
    keys = {**KEYS, "dof_names": "model.dof_names", "input_names": "model.input_names"}
    files = {**FILES, "dof_names": "/data/dofs.txt", "input_names": "/data/inputs.txt"}

    def build(dofs, inputs):
        return make_model(
            M,
            C,
            K,
            B,
            dof_names=dofs,
            input_names=inputs,
            files=files,
            keys=keys,
            mass_matrix="general",
        )

    with pytest.raises(InputError) as excinfo:
        build(["a", "b"], INPUTS)
    assert_error(excinfo, Path("dofs.txt"), "model.dof_names", "2 DOF names", "3")
    with pytest.raises(InputError) as excinfo:
        build(DOFS, ["a", "b", "c"])
    assert_error(excinfo, Path("inputs.txt"), "model.input_names", "3 input names", "2")
    with pytest.raises(InputError) as excinfo:
        build(["a", "b", "a"], INPUTS)
    assert_error(excinfo, Path("dofs.txt"), "model.dof_names", "unique", "'a' at positions 1, 3")
    with pytest.raises(InputError) as excinfo:
        build(DOFS, ["x", " "])
    assert_error(excinfo, Path("inputs.txt"), "model.input_names", "empty")


def test_default_keys() -> None:
    with pytest.raises(InputError) as excinfo:
        make_model(M, C, np.eye(2), B, mass_matrix="general")
    assert excinfo.value.key == "K"
    assert excinfo.value.file is None


def test_model_from_files_end_to_end(tmp_path: Path) -> None:
    p = tmp_path / "vehicle.mat"
    write_mat73(p, M=M, C=C, K=K, B=B, dofs=DOFS, inputs=INPUTS)
    keys = {r: f"model.{r}" for r in "MCKB"}
    arrays = {r: read_matrix(p, r, key=keys[r]) for r in "MCKB"}
    model = make_model(
        **arrays,
        dof_names=read_names(p, "dofs", key="model.dof_names"),
        input_names=read_names(p, "inputs", key="model.input_names"),
        source=p.name,
        files={r: str(p) for r in "MCKB"},
        keys=keys,
        mass_matrix="general",
    )
    np.testing.assert_array_equal(model.B, B)
    assert model.input_names == tuple(INPUTS)


# ---------------------------------------------------------------------------------------------
# dof_index / input_index
# ---------------------------------------------------------------------------------------------


@pytest.fixture
def model() -> ExportedModel:
    return make_model(M, C, K, B, dof_names=DOFS, input_names=INPUTS, mass_matrix="general")


def test_dof_index(model: ExportedModel) -> None:
    assert dof_index(model, "bogie_yaw") == 2
    assert dof_index(model, "Body_Pitch") == 1
    assert dof_index(model, 1) == 0
    assert dof_index(model, np.int64(3)) == 2
    assert dof_index(model, "2") == 1
    assert input_index(model, "track_right") == 1
    assert input_index(model, "TRACK_LEFT") == 0
    assert input_index(model, 2) == 1


def test_dof_index_errors(model: ExportedModel) -> None:
    with pytest.raises(InputError) as excinfo:
        dof_index(model, "bogie_yw", file="job.yaml", key="network.dofs")
    assert_error(excinfo, Path("job.yaml"), "network.dofs", "unknown DOF", "'bogie_yaw'")
    for bad in (0, 4, -1):
        with pytest.raises(InputError) as excinfo:
            dof_index(model, bad, key="network.dofs")
        assert_error(excinfo, None, "network.dofs", "out of range", "1 to 3")
    for bad in (True, 1.5, None):
        with pytest.raises(InputError) as excinfo:
            dof_index(model, bad, key="network.dofs")
        assert_error(excinfo, None, "network.dofs", "1-based index")
    with pytest.raises(InputError) as excinfo:
        input_index(model, "track_middle", key="inputs")
    assert_error(excinfo, None, "inputs", "unknown input", "did you mean")


def test_case_insensitive_ambiguity() -> None:
    model = make_model(M, C, K, B, dof_names=["Yaw", "yaw", "z"], mass_matrix="general")
    assert dof_index(model, "yaw") == 1
    with pytest.raises(InputError) as excinfo:
        dof_index(model, "YAW", key="k")
    assert_error(excinfo, None, "k", "exact name")
