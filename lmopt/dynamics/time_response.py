"""Fast exact time responses: modal IIR filters instead of a per-sample Python loop.

:func:`lmopt.dynamics.responses.simulate` discretises ``xdot = A x + B u`` exactly (first- or
zero-order hold) and then steps ``x[k+1] = Phi x[k] + G0 u[k] + G1 u[k+1]`` one sample at a
time in Python. Here the same discretisation (:func:`lmopt.dynamics.responses.discretise`) is
computed once and the recursion is decoupled:

``modal`` (well-conditioned systems)
    ``A`` (balanced) is diagonalised, ``A = V diag(lambda) V^-1``, so
    ``Phi = V diag(mu) V^-1`` with ``mu = exp(lambda dt)``. Each modal coordinate is a
    first-order recursion ``z[k+1] = mu z[k] + e[k]`` run by :func:`scipy.signal.lfilter`
    along the time axis (one C loop per mode, one mode of each conjugate pair). Two
    kernels: ``"complex"`` filters ``z`` itself (complex coefficients) and maps all outputs
    at the end; ``"sos"`` (the default for up to two outputs) filters, per output, the real
    contribution ``Re(c z)`` of a pair as one real second-order all-pole section fed by a
    real FIR combination of the inputs (``(Re(c e)[k] - Re(c conj(mu) e)[k-1]) /
    (1 - 2 Re(mu) q^-1 + |mu|^2 q^-2)``), about three times faster. Used when the
    eigenvector matrix has ``cond(V) <= cond_max`` and reproduces ``Phi`` to ``1e-10``.
``schur`` (defective or nearly defective systems)
    The real Schur form of ``A`` is reordered (LAPACK ``dtrsen``) to put the
    ill-conditioned eigenvalues (condition number above ``kappa_bad``, or, when ``V`` is
    numerically singular, within ``1e-6 max|lambda|`` of another eigenvalue: e.g. the
    Jordan blocks at 0 of the paper realisation) in a leading block, which a Sylvester
    equation decouples from the rest: two real systems, discretised exactly and
    separately. The rest goes the ``modal`` way; the small leading block is propagated
    by a log-depth doubling scan (``log2(len(t))`` matrix products over the whole record,
    no per-sample loop).
``scan`` (last resort)
    The doubling scan on the whole state: ``O(len(t) N^2 log len(t))``, always exact in
    exact arithmetic, no eigenvectors needed.

The path taken is :attr:`FastPropagator.method`. Times in s, frequencies in Hz, outputs in
the units of each :class:`~lmopt.dynamics.statespace.Output`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sla

from lmopt.dynamics.responses import discretise, uniform_step
from lmopt.dynamics.statespace import StateSpace


def lfilter(*args: Any, **kwargs: Any) -> Any:
    """:func:`scipy.signal.lfilter`, imported when first used (``scipy.signal`` takes
    about half of ``import lmopt``)."""
    from scipy.signal import lfilter as _lfilter

    return _lfilter(*args, **kwargs)


_SLOW = 2e-3
"""Modes with ``|lambda dt|`` below this are filtered as complex first-order recursions."""

__all__ = [
    "FastPropagator",
    "harmonic_response_fast",
    "scan_recursion",
    "simulate_fast",
    "step_response_fast",
]


def scan_recursion(Phi: np.ndarray, c: np.ndarray) -> np.ndarray:
    """All states of ``x[k] = Phi x[k-1] + c[k]`` (``x[-1] = 0``) by a doubling scan.

    Parameters
    ----------
    Phi:
        b x b transition matrix (real or complex).
    c:
        (T, b) forcing; put the initial state in ``c[0]``.

    Returns
    -------
    numpy.ndarray
        (T, b) states ``x[0] .. x[T-1]``. ``ceil(log2 T)`` passes, each one (T x b) @ (b x b)
        product: ``S[k] += Phi^(2^j) S[k - 2^j]``.
    """
    S = np.array(c, dtype=np.result_type(Phi, c, float), copy=True)
    P = np.array(Phi, dtype=S.dtype, copy=True)
    T = S.shape[0]
    d = 1
    while d < T:
        S[d:] = S[d:] + S[:-d] @ P.T
        d *= 2
        if d < T:
            P = P @ P
    return S


def _modes_filter(mu: np.ndarray, e_t: np.ndarray, z0: np.ndarray) -> np.ndarray:
    """``z[k+1] = mu z[k] + e[k]`` for each mode; returns (k, T) rows with ``z[0] = z0``.

    ``e_t`` is (k, T - 1), one row per mode. A mode with real ``mu``, real forcing and a
    real initial value is filtered in real arithmetic.
    """
    k, n1 = e_t.shape
    Z = np.empty((k, n1 + 1), dtype=complex)
    Z[:, 0] = z0
    one = np.ones(1)
    for i in range(k):
        m = mu[i]
        row = e_t[i]
        if m.imag == 0.0 and z0[i].imag == 0.0 and not np.any(row.imag):
            a = np.array([1.0, -m.real])
            zi = np.array([m.real * z0[i].real])
            Z[i, 1:], _ = lfilter(one, a, np.ascontiguousarray(row.real), zi=zi)
        else:
            a = np.array([1.0, -m], dtype=complex)
            zi = np.array([m * z0[i]], dtype=complex)
            Z[i, 1:], _ = lfilter(one, a, np.ascontiguousarray(row, dtype=complex), zi=zi)
    return Z


@dataclass
class FastPropagator:
    """An exact discretisation of a state space, decoupled for fast simulation.

    Build with :meth:`build`; :meth:`run` then simulates any input record on the same time
    step. Internal coordinates ``xi = W^-1 x_b`` of the balanced state ``x_b``.

    Attributes
    ----------
    method:
        ``"modal"``, ``"schur"`` or ``"scan"`` (see the module docstring).
    dt:
        Time step, s.
    hold:
        ``"foh"`` or ``"zoh"``.
    cond:
        Condition number of the (balanced) eigenvector matrix; inf if not diagonalisable.
    n_block:
        Size of the block propagated by the scan (0 for ``modal``).
    """

    method: str
    dt: float
    hold: str
    cond: float
    n_block: int
    _Winv: np.ndarray  # xi = Winv x_b  (for x0)
    _G0: np.ndarray  # in xi coordinates
    _G1: np.ndarray
    _Cx: np.ndarray  # y = Re(Cx xi) + D u (conjugate weights folded in)
    _D: np.ndarray
    _mu: np.ndarray  # diagonal part
    _Phi_blk: np.ndarray  # leading block for the scan
    _sel: np.ndarray | None  # modal: indices of the kept modes of each conjugate pair
    _scale: np.ndarray  # balancing: x = scale * x_b
    _lam: np.ndarray | None = None  # modal: continuous eigenvalues of the kept modes, 1/s
    kernel: str = "auto"
    _split: tuple | None = None  # schur: (modal part, scanned block, state maps)
    _Cb: np.ndarray | None = None  # output matrix of the balanced state

    @classmethod
    def build(
        cls,
        ss: StateSpace,
        dt: float,
        hold: str = "foh",
        *,
        method: str = "auto",
        cond_max: float = 1e6,
        kappa_bad: float = 1e4,
    ) -> FastPropagator:
        """Discretise ``ss`` on step ``dt`` (s) and decouple it.

        Parameters
        ----------
        ss:
            The continuous state space.
        dt:
            Time step, s.
        hold:
            ``"foh"`` (inputs linear between samples) or ``"zoh"`` (held).
        method:
            ``"auto"`` (modal if well-conditioned, else schur, else scan), ``"modal"``,
            ``"schur"`` or ``"scan"``.
        cond_max:
            Largest eigenvector condition number accepted for the modal path.
        kappa_bad:
            Eigenvalue condition number above which a mode goes to the scanned block.
        """
        if method not in ("auto", "modal", "schur", "scan"):
            raise ValueError(f"method '{method}' is not one of auto, modal, schur, scan")
        A = np.asarray(ss.A, float)
        B = np.asarray(ss.B, float)
        C = np.asarray(ss.C, float)
        D = np.asarray(ss.D, float)
        N = A.shape[0]
        if N:
            _, (scale, _) = sla.matrix_balance(A, permute=False, separate=True)
            scale = np.asarray(scale, float)
        else:
            scale = np.ones(0)
        Ab = A * scale[None, :] / scale[:, None]
        Bb = B / scale[:, None]
        Cb = C * scale[None, :]
        Phi, G0, G1 = discretise(Ab, Bb, dt, hold)
        common = dict(dt=float(dt), hold=hold, _D=D, _scale=scale, _Cb=Cb)
        lam = V = Vi = None
        cond = np.inf
        if method in ("auto", "modal", "schur") and N:
            lam, V = sla.eig(Ab)
            with np.errstate(all="ignore"):
                cond = float(np.linalg.cond(V))
                if np.isfinite(cond) and cond < 1e15:
                    Vi = np.linalg.inv(V)
        if method in ("auto", "modal") and N and Vi is not None and cond <= cond_max:
            mu = np.exp(lam * dt)
            rec = (V * mu[None, :]) @ Vi
            err = np.linalg.norm(rec - Phi) / max(np.linalg.norm(Phi), 1e-300)
            if err <= 1e-10:
                return cls._modal(lam, mu, V, Vi, G0, G1, Cb, cond, common)
            if method == "modal":
                raise ValueError(f"modal form does not reproduce Phi (relative error {err:.2g})")
        elif method == "modal":
            raise ValueError(f"the system is not diagonalisable well enough (cond {cond:.2g})")
        if method in ("auto", "schur") and N and lam is not None:
            out = cls._schur(Ab, Bb, Cb, D, lam, V, Vi, cond, kappa_bad, cond_max, common)
            if out is not None:
                return out
            if method == "schur":
                raise ValueError("no well-conditioned Schur splitting of the system")
        # scan on the whole (balanced, real) state
        return cls(
            method="scan",
            cond=cond,
            n_block=N,
            _Winv=np.eye(N),
            _G0=G0,
            _G1=G1,
            _Cx=Cb,
            _mu=np.zeros(0),
            _Phi_blk=Phi,
            _sel=None,
            **common,
        )

    @classmethod
    def _modal(
        cls,
        lam: np.ndarray,
        mu: np.ndarray,
        V: np.ndarray,
        Vi: np.ndarray,
        G0: np.ndarray,
        G1: np.ndarray,
        Cb: np.ndarray,
        cond: float,
        common: dict,
    ) -> FastPropagator:
        """The modal form: one mode of each conjugate pair, conjugate weight 2 on outputs."""
        # one mode per conjugate pair: LAPACK returns exact conjugates, adjacent
        real = lam.imag == 0.0
        pos = lam.imag > 0.0
        sel = np.flatnonzero(real | pos)
        pairs_ok = np.sum(pos) == np.sum(lam.imag < 0.0)
        if not pairs_ok:  # keep every mode (no pairing)
            sel = np.arange(lam.size)
            w = np.ones(lam.size)
        else:
            w = np.where(real[sel], 1.0, 2.0)
        Vs = Vi[sel].copy()
        Vsel = V[:, sel].copy()
        r_sel = real[sel]
        Vs[r_sel] = Vs[r_sel].real  # exactly real for real eigenvalues
        Vsel[:, r_sel] = Vsel[:, r_sel].real
        # real modes: real eigenvectors from LAPACK, so keep them real
        G0m = Vs @ G0
        G1m = Vs @ G1
        Cx = (Cb @ Vsel) * w[None, :]
        return cls(
            method="modal",
            cond=cond,
            n_block=0,
            _Winv=Vs,
            _G0=G0m,
            _G1=G1m,
            _Cx=Cx,
            _mu=mu[sel],
            _Phi_blk=np.zeros((0, 0)),
            _sel=sel,
            _lam=lam[sel],
            **common,
        )

    @classmethod
    def _schur(
        cls,
        Ab: np.ndarray,
        Bb: np.ndarray,
        Cb: np.ndarray,
        D: np.ndarray,
        lam: np.ndarray,
        V: np.ndarray,
        Vi: np.ndarray | None,
        cond: float,
        kappa_bad: float,
        cond_max: float,
        common: dict,
    ) -> FastPropagator | None:
        """Split the ill-conditioned eigenvalues (scanned) from the rest (modal filters).

        Real Schur form ``Ab = Q T Q^T`` reordered (LAPACK ``dtrsen``) so that the bad
        eigenvalues lead, ``T = [[T11, T12], [0, T22]]``; with ``T11 X - X T22 = -T12`` the
        coordinates ``xi1 = y1 - X y2``, ``y2`` (``y = Q^T x``) give two decoupled real
        systems ``(T11, B1 - X B2, C Q1)`` and ``(T22, B2, C (Q1 X + Q2))``, discretised
        exactly and separately (the exact discretisation of a block-diagonal system is
        block diagonal).
        """
        N = Ab.shape[0]
        # ill-conditioned eigenvalues: a large condition number (or, without V^-1, a
        # near-multiple eigenvalue), joined by the eigenvalues close to them
        rho = max(float(np.max(np.abs(lam))), 1e-300)
        gap = np.abs(lam[:, None] - lam[None, :])
        np.fill_diagonal(gap, np.inf)
        if Vi is not None:
            bad = np.linalg.norm(V, axis=0) * np.linalg.norm(Vi, axis=1) > kappa_bad
        else:
            bad = np.any(gap <= 1e-6 * rho, axis=1)
        bad |= np.any((gap <= 1e-6 * rho) & bad[None, :], axis=1)
        if not np.any(bad) or np.all(bad):
            return None
        Ts, Q = sla.schur(Ab, output="real")
        ev = np.empty(N, dtype=complex)
        pair = np.zeros(N, dtype=bool)  # first row of a 2 x 2 block
        i = 0
        while i < N:
            if i + 1 < N and Ts[i + 1, i] != 0.0:
                ev[i : i + 2] = np.linalg.eigvals(Ts[i : i + 2, i : i + 2])
                pair[i] = True
                i += 2
            else:
                ev[i] = Ts[i, i]
                i += 1
        select = np.zeros(N, dtype=np.int32)
        free = np.ones(N, dtype=bool)
        for lb in lam[bad]:
            j = int(np.argmin(np.where(free, np.abs(ev - lb), np.inf)))
            select[j] = 1
            free[j] = False
        for i in np.flatnonzero(pair):
            select[i] = select[i + 1] = max(select[i], select[i + 1])
        Ts, Q, _, _, m, _, _, info = sla.lapack.dtrsen(select, Ts, Q, job="N")
        m = int(m)
        if info != 0 or m in (0, N):
            return None
        T11, T12, T22 = Ts[:m, :m], Ts[:m, m:], Ts[m:, m:]
        try:
            X = sla.solve_sylvester(T11, -T22, -T12)
        except (np.linalg.LinAlgError, ValueError):
            return None
        if not np.all(np.isfinite(X)) or np.linalg.norm(X) > 1e6:
            return None
        Q1, Q2 = Q[:, :m], Q[:, m:]
        QB = Q.T @ Bb
        zero_d = np.zeros_like(D)
        good = StateSpace(T22, QB[m:], Cb @ (Q1 @ X + Q2), zero_d)
        blk = StateSpace(T11, QB[:m] - X @ QB[m:], Cb @ Q1, zero_d)
        dt, hold = common["dt"], common["hold"]
        try:
            p_good = cls.build(good, dt, hold, method="modal", cond_max=cond_max)
        except ValueError:
            return None
        p_blk = cls.build(blk, dt, hold, method="scan")
        maps = (Q2.T, Q1.T - X @ Q2.T)  # balanced state -> (good, block) states
        return cls(
            method="schur",
            cond=cond,
            n_block=m,
            _Winv=np.zeros((0, N)),
            _G0=np.zeros((0, Bb.shape[1])),
            _G1=np.zeros((0, Bb.shape[1])),
            _Cx=np.zeros((Cb.shape[0], 0)),
            _mu=np.zeros(0),
            _Phi_blk=np.zeros((0, 0)),
            _sel=None,
            _split=(p_good, p_blk, maps),
            **common,
        )

    def run(
        self, u: np.ndarray, x0: np.ndarray | None = None, *, kernel: str | None = None
    ) -> np.ndarray:
        """Outputs (len(u), n_outputs) for inputs ``u`` (len(u) x n_inputs) from state ``x0``.

        ``kernel`` (modal path only; default :attr:`kernel`): ``"sos"`` filters, per output,
        each real mode and each conjugate pair as one real first- or second-order all-pole
        section fed by an FIR combination of the inputs (the fastest for few outputs);
        ``"complex"`` filters each mode once as a complex first-order recursion and maps
        all outputs at the end; ``"auto"`` takes ``"sos"`` for up to 2 outputs.
        """
        u = np.asarray(u, dtype=float)
        N = self._scale.size
        y = u @ self._D.T
        if N == 0 or u.shape[0] < 2:
            if N and u.shape[0] == 1 and x0 is not None:
                y = y + self._Cb @ (np.asarray(x0, float) / self._scale)
            return y
        xb0 = None if x0 is None else np.asarray(x0, float) / self._scale
        uT = np.ascontiguousarray(u.T)
        kernel = self.kernel if kernel is None else kernel
        if kernel not in ("auto", "sos", "complex"):
            raise ValueError(f"kernel '{kernel}' is not one of auto, sos, complex")
        if self.method == "modal":
            n_out = self._Cx.shape[0]
            if kernel == "sos" or (kernel == "auto" and n_out <= 2):
                y = y + self._run_sos(uT)
                if xb0 is not None and np.any(xb0):
                    y = y + self._free(self._Winv @ xb0, u.shape[0])
                return y
        if self._split is not None:
            p_good, p_blk, (to_good, to_blk) = self._split
            x_good = None if xb0 is None else to_good @ xb0
            x_blk = None if xb0 is None else to_blk @ xb0
            return y + p_good.run(u, x_good, kernel=kernel) + p_blk.run(u, x_blk)
        e_t = self._G0 @ uT[:, :-1]  # (N, T - 1): one row per internal coordinate
        if self.hold == "foh":
            e_t += self._G1 @ uT[:, 1:]
        xi0 = self._Winv @ (np.zeros(N) if xb0 is None else xb0)
        if self.method == "modal":
            Z = _modes_filter(self._mu, e_t, xi0)
            return y + np.real(self._Cx @ Z).T
        if self.method == "scan":
            c = np.vstack([xi0[None, :], e_t.T])
            X = scan_recursion(self._Phi_blk, c)
            return y + np.real(X @ self._Cx.T)
        raise AssertionError(f"unknown method {self.method}")  # pragma: no cover

    def _run_sos(self, uT: np.ndarray) -> np.ndarray:
        """Zero-state outputs (T, n_out) of the modal form by real sections, per output.

        Mode ``i`` with coefficient ``c`` (conjugate weight folded in) contributes
        ``Re(c z_i)``, ``z_i[k+1] = mu z_i[k] + e_i[k]``. For a real mode that is
        ``1/(1 - mu q^-1)`` applied to ``c e_i``; for a pair it is
        ``(Re(c e_i)[k] - Re(c conj(mu) e_i)[k-1]) / (1 - 2 Re(mu) q^-1 + |mu|^2 q^-2)``, and
        ``e_i = g0 u[k] + g1 u[k+1]``, so every section input is a real FIR of ``u``.

        The round-off of a second-order section grows like ``|lambda dt|^-2`` for poles
        close to ``z = 1`` (about 3e-10 relative at ``|lambda dt| = 4e-4`` on the 17-DOF
        vehicle), so modes slower than ``|lambda dt| < _SLOW`` (2e-3, about 1e-11)
        are filtered as complex first-order recursions instead (accuracy independent of
        ``dt``).
        """
        mu = self._mu
        n_t = uT.shape[1]
        if self.hold == "foh":
            U2 = np.vstack([uT[:, :-1], uT[:, 1:]])
            G = np.hstack([self._G0, self._G1])
        else:
            U2 = np.ascontiguousarray(uT[:, :-1])
            G = self._G0
        out = np.zeros((self._Cx.shape[0], n_t))
        slow = np.abs(np.log(np.where(mu == 0, 1e-300, mu))) < _SLOW
        if np.any(slow):
            Z = _modes_filter(mu[slow], G[slow] @ U2, np.zeros(int(np.sum(slow)), complex))
            out += np.real(self._Cx[:, slow] @ Z)
        fast = np.flatnonzero(~slow)
        if fast.size == 0:
            return out.T
        mu, G = mu[fast], G[fast]
        real = mu.imag == 0.0
        # [U2; U2 delayed one sample]: the pair sections need e[k] and e[k-1]
        U3 = np.zeros((2 * U2.shape[0], U2.shape[1]))
        U3[: U2.shape[0]] = U2
        U3[U2.shape[0] :, 1:] = U2[:, :-1]
        one = np.ones(1)
        dens = [
            np.array([1.0, -m.real])
            if real[i]
            else np.array([1.0, -2.0 * m.real, m.real * m.real + m.imag * m.imag])
            for i, m in enumerate(mu)
        ]
        for o in range(self._Cx.shape[0]):
            c = self._Cx[o, fast]
            R1 = np.real(c[:, None] * G)
            R2 = np.where(real[:, None], 0.0, -np.real((c * np.conj(mu))[:, None] * G))
            W = np.hstack([R1, R2]) @ U3  # (k, T - 1) section inputs
            acc = np.zeros(n_t - 1)
            for i in range(mu.size):
                acc += lfilter(one, dens[i], W[i])
            out[o, 1:] += acc
        return out.T

    def _free(self, xi0: np.ndarray, n_t: int) -> np.ndarray:
        """Free response (T, n_out) of the modal form from ``xi0``: ``z_i[k] = mu_i^k z_i[0]``."""
        k = np.arange(n_t) * self.dt
        assert self._lam is not None
        P = np.exp(self._lam[:, None] * k[None, :]) * xi0[:, None]
        return np.real(self._Cx @ P).T


def simulate_fast(
    ss: StateSpace,
    t: np.ndarray,
    u: np.ndarray,
    hold: str = "foh",
    *,
    x0: np.ndarray | None = None,
    method: str = "auto",
    kernel: str = "auto",
) -> np.ndarray:
    """Response to sampled inputs ``u`` (len(t) x n_inputs) at uniform times ``t`` (s).

    The same contract as :func:`lmopt.dynamics.responses.simulate`: exact for inputs linear
    (``foh``) or constant (``zoh``) between samples, zero initial state unless ``x0``;
    returns the outputs, shape (len(t), n_outputs). ``method`` as for
    :meth:`FastPropagator.build`, ``kernel`` as for :meth:`FastPropagator.run`.
    """
    t = np.asarray(t, dtype=float)
    dt = uniform_step(t)
    u = np.asarray(u, dtype=float).reshape(t.size, -1)
    if u.shape[1] != ss.B.shape[1]:
        raise ValueError(f"u has {u.shape[1]} columns, the system {ss.B.shape[1]} inputs")
    return FastPropagator.build(ss, dt, hold, method=method).run(u, x0, kernel=kernel)


def step_response_fast(
    ss: StateSpace, t: np.ndarray, input_index: int, amplitude: float = 1.0
) -> np.ndarray:
    """As :func:`lmopt.dynamics.responses.step_response`: a step of ``amplitude`` at t = 0, zero
    state."""
    from lmopt.dynamics.responses import step_response

    return step_response(ss, t, input_index, amplitude, simulator=simulate_fast)


def harmonic_response_fast(
    ss: StateSpace,
    t: np.ndarray,
    input_index: int,
    f_hz: float,
    amplitude: float = 1.0,
    phase: float = 0.0,
) -> np.ndarray:
    """Like :func:`~lmopt.dynamics.responses.harmonic_response`:
    ``amplitude sin(2 pi f_hz t + phase)``.

    Exact: the sine is the first state of an oscillator appended to the system, and the
    autonomous augmented system is propagated by :class:`FastPropagator`.
    """
    t = np.asarray(t, dtype=float)
    dt = uniform_step(t)
    w = 2.0 * np.pi * f_hz
    N = ss.n_states
    Aa = np.zeros((N + 2, N + 2))
    Aa[:N, :N] = ss.A
    Aa[:N, N] = ss.B[:, input_index]
    Aa[N:, N:] = [[0.0, w], [-w, 0.0]]
    Ca = np.hstack([ss.C, ss.D[:, [input_index]], np.zeros((ss.C.shape[0], 1))])
    aug = StateSpace(Aa, np.zeros((N + 2, 0)), Ca, np.zeros((ss.C.shape[0], 0)), ss.realisation)
    z0 = np.zeros(N + 2)
    z0[N:] = amplitude * np.array([np.sin(phase), np.cos(phase)])
    prop = FastPropagator.build(aug, dt, "zoh")
    return prop.run(np.zeros((t.size, 0)), z0)
