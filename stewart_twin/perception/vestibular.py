"""Human vestibular perception: semicircular canals and otoliths (seed paper, eqs 16-21).

One linear model, used by the perception pipeline (aircraft and simulator) and by the MPC's
prediction model alike; discretised exactly (zero-order hold) at any sample time.

Signals and signs (aircraft body axes: x forward, y right, z down)
-------------------------------------------------------------------
* Input ``u = [f_x, f_y, f_z, w_x, w_y, w_z]``: specific force (m/s^2; ``(0, 0, -g)`` at rest)
  and angular rate (rad/s; p, q, r).
* Output ``y = [f^_x, f^_y, f^_z, w^_x, w^_y, w^_z]``: perceived specific force and rate.
* Canal (eq 16), per rotational axis: ``w^/w = K tau_L s / ((1 + tau_L s)(1 + tau_S s))`` with
  ``K = 5.73``, ``tau_L = 80 s``, ``tau_S = 5.73 s`` (Telban). DC gain 0.
* Otolith (eq 17), per translational axis:
  ``f^/f = K (1 + tau_a s) / ((1 + tau_L s)(1 + tau_S s))`` with ``K = 0.4``, ``tau_a = 10 s``,
  ``tau_L = 5 s``, ``tau_S = 0.016 s``. DC gain 0.4.
* Tilt coordination (eqs 20-21): a platform tilt enters the specific force through
  ``B_bar = [[0, g, 0], [-g, 0, 0], [0, 0, 0]]`` acting on ``(phi, theta, psi)``, so a nose-up
  pitch ``theta > 0`` is felt as ``f_x = +g theta`` (pushed back into the seat, like a forward
  acceleration) and a right roll ``phi > 0`` as ``f_y = -g phi``.

Each second-order transfer function is realised in diagonal (modal) form with the residues split
evenly between B and C; that realisation is well scaled (``tf2ss`` forms are not, which
conditions the MPC's QP badly).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.signal
from numpy.typing import ArrayLike, NDArray

from stewart_twin.core.frames import GRAVITY_MPS2

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class PerceptionThresholds:
    """Human sensory thresholds (seed paper Table 1).

    Attributes
    ----------
    f_mps2 : ndarray (3,)
        Specific-force thresholds surge, sway, heave (m/s^2).
    omega_rad_s : ndarray (3,)
        Angular-rate thresholds roll, pitch, yaw (rad/s).
    """

    f_mps2: F64 = field(default_factory=lambda: np.array([0.17, 0.17, 0.28]))
    omega_rad_s: F64 = field(default_factory=lambda: np.radians([3.6, 3.0, 2.6]))

    def __post_init__(self) -> None:
        for name in ("f_mps2", "omega_rad_s"):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != (3,) or not np.all(a > 0.0):
                raise ValueError(f"PerceptionThresholds.{name} must be 3 positive numbers")
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    @property
    def all6(self) -> F64:
        """Thresholds in channel order surge, sway, heave, roll, pitch, yaw."""
        return np.concatenate([self.f_mps2, self.omega_rad_s])


TABLE1 = PerceptionThresholds()
"""The seed paper's Table 1."""


@dataclass(frozen=True)
class VestibularParams:
    """Parameters of eqs (16) and (17) (Telban's canal and otolith models).

    Attributes
    ----------
    canal_gain, canal_tau_long_s, canal_tau_short_s : float
        ``K``, ``tau_L`` (s) and ``tau_S`` (s) of eq (16).
    otolith_gain, otolith_tau_lead_s, otolith_tau_long_s, otolith_tau_short_s : float
        ``K``, ``tau_a`` (s), ``tau_L`` (s), ``tau_S`` (s) of eq (17).
    """

    canal_gain: float = 5.73
    canal_tau_long_s: float = 80.0
    canal_tau_short_s: float = 5.73
    otolith_gain: float = 0.4
    otolith_tau_lead_s: float = 10.0
    otolith_tau_long_s: float = 5.0
    otolith_tau_short_s: float = 0.016

    def __post_init__(self) -> None:
        for name, value in self.__dict__.items():
            if not (np.isfinite(value) and value > 0.0):
                raise ValueError(f"VestibularParams.{name} must be finite and > 0, got {value!r}")
        if self.canal_tau_long_s == self.canal_tau_short_s:
            raise ValueError("VestibularParams: canal time constants must differ")
        if self.otolith_tau_long_s == self.otolith_tau_short_s:
            raise ValueError("VestibularParams: otolith time constants must differ")


@dataclass(frozen=True)
class StateSpace:
    """Continuous LTI system ``x' = A x + B u``, ``y = C x + D u``."""

    a: F64
    b: F64
    c: F64
    d: F64

    @property
    def n_states(self) -> int:
        """Number of states."""
        return self.a.shape[0]

    def freqresp(self, omega_rad_s: ArrayLike) -> NDArray[np.complex128]:
        """Frequency response ``C (jw I - A)^-1 B + D``, shape (n_freq, n_out, n_in)."""
        w = np.atleast_1d(np.asarray(omega_rad_s, dtype=float))
        eye = np.eye(self.n_states)
        return np.stack(
            [self.c @ np.linalg.solve(1j * wk * eye - self.a, self.b) + self.d for wk in w]
        )

    def dc_gain(self) -> F64:
        """Steady-state gain ``D - C A^-1 B`` (A must be invertible)."""
        return self.d - self.c @ np.linalg.solve(self.a, self.b)

    def discretize(self, dt_s: float) -> DiscreteStateSpace:
        """Exact zero-order-hold discretisation at sample time ``dt_s`` (s)."""
        if not (np.isfinite(dt_s) and dt_s > 0.0):
            raise ValueError(f"dt_s must be finite and > 0, got {dt_s!r}")
        n, m = self.b.shape
        big = np.zeros((n + m, n + m))
        big[:n, :n] = self.a
        big[:n, n:] = self.b
        e = scipy.linalg.expm(big * dt_s)
        return DiscreteStateSpace(e[:n, :n], e[:n, n:], self.c.copy(), self.d.copy(), dt_s)


@dataclass(frozen=True)
class DiscreteStateSpace:
    """Discrete LTI system ``x[k+1] = A x[k] + B u[k]``, ``y[k] = C x[k] + D u[k]``."""

    a: F64
    b: F64
    c: F64
    d: F64
    dt_s: float

    def steady_state(self, u: ArrayLike) -> F64:
        """State adapted to a constant input ``u``: ``x = (I - A)^-1 B u``."""
        n = self.a.shape[0]
        return np.linalg.solve(np.eye(n) - self.a, self.b @ np.asarray(u, dtype=float))

    def freqresp(self, omega_rad_s: ArrayLike) -> NDArray[np.complex128]:
        """Response ``C (zI - A)^-1 B + D`` at ``z = exp(j w dt)``, shape (n_freq, n_out, n_in)."""
        w = np.atleast_1d(np.asarray(omega_rad_s, dtype=float))
        eye = np.eye(self.a.shape[0])
        return np.stack(
            [
                self.c @ np.linalg.solve(np.exp(1j * wk * self.dt_s) * eye - self.a, self.b)
                + self.d
                for wk in w
            ]
        )

    def simulate(self, u: ArrayLike, x0: ArrayLike | None = None) -> F64:
        """Outputs for the input sequence ``u`` (N, n_in) from state ``x0`` (zeros if None).

        A diagonal ``A`` (the modal vestibular model) runs each state as a first-order
        recursion in :func:`scipy.signal.lfilter`; any other ``A`` steps the full state.
        """
        u = np.asarray(u, dtype=float)
        x = np.zeros(self.a.shape[0]) if x0 is None else np.array(x0, dtype=float)
        # y = C x + D u for all samples at once once the state sequence is known.
        xs = np.empty((u.shape[0], x.shape[0]))
        bu = u @ self.b.T
        a = self.a
        poles = np.diag(a)
        # Non-finite values take the stepping path (its A @ x spreads them to every state).
        if (
            u.shape[0] > 0
            and np.array_equal(a, np.diag(poles))
            and np.all(np.isfinite(bu))
            and np.all(np.isfinite(x))
        ):
            # x[k+1] = a_i x[k] + bu[k] with x[0] = x0: lfilter of bu by z^-1 / (1 - a_i z^-1).
            for i, pole in enumerate(poles):
                xs[:, i] = scipy.signal.lfilter(
                    [0.0, 1.0], [1.0, -pole], bu[:, i], zi=x[i : i + 1]
                )[0]
        else:
            for k in range(u.shape[0]):
                xs[k] = x
                x = a @ x + bu[k]
        return xs @ self.c.T + u @ self.d.T


def _second_order_modal(
    num: tuple[float, float], poles: tuple[float, float]
) -> tuple[F64, F64, F64, F64]:
    """Diagonal realisation of ``(n1 s + n0) / ((s - p1)(s - p2))``, real distinct poles."""
    n1, n0 = num
    p1, p2 = poles
    r1 = (n1 * p1 + n0) / (p1 - p2)
    r2 = (n1 * p2 + n0) / (p2 - p1)
    sb = np.sqrt(np.abs([r1, r2]))
    # A zero residue (pole-zero cancellation, e.g. otolith tau_lead == tau_long) would give 0/0:
    # keep that mode controllable but unobservable instead.
    sb = np.where(sb > 0.0, sb, 1.0)
    a = np.diag([p1, p2])
    b = sb.reshape(2, 1)
    c = (np.array([r1, r2]) / sb).reshape(1, 2)
    return a, b, c, np.zeros((1, 1))


def _blkdiag3(a: F64, b: F64, c: F64, d: F64) -> StateSpace:
    return StateSpace(
        scipy.linalg.block_diag(a, a, a),
        scipy.linalg.block_diag(b, b, b),
        scipy.linalg.block_diag(c, c, c),
        scipy.linalg.block_diag(d, d, d),
    )


TILT_MATRIX: F64 = np.array([[0.0, GRAVITY_MPS2, 0.0], [-GRAVITY_MPS2, 0.0, 0.0], [0.0, 0.0, 0.0]])
"""B_bar of eq (20): platform ``(phi, theta, psi)`` (rad) -> specific force (m/s^2)."""


class VestibularModel:
    """The vestibular model of eqs (16)-(21), three axes each of canals and otoliths.

    Parameters
    ----------
    params : VestibularParams, optional
        Transfer-function constants; literature defaults if omitted.
    """

    def __init__(self, params: VestibularParams | None = None) -> None:
        self.params = params or VestibularParams()
        self.canal = self._canal_siso()
        self.otolith = self._otolith_siso()
        oto3 = _blkdiag3(self.otolith.a, self.otolith.b, self.otolith.c, self.otolith.d)
        can3 = _blkdiag3(self.canal.a, self.canal.b, self.canal.c, self.canal.d)
        self.ss = StateSpace(
            scipy.linalg.block_diag(oto3.a, can3.a),
            scipy.linalg.block_diag(oto3.b, can3.b),
            scipy.linalg.block_diag(oto3.c, can3.c),
            scipy.linalg.block_diag(oto3.d, can3.d),
        )
        """Full model: u = [f(3), w(3)] -> y = [f^(3), w^(3)]; states [otolith 6, canal 6]."""

    # -- transfer functions, evaluated directly from the formulas -------------------------
    def canal_tf(self, s: ArrayLike) -> NDArray[np.complex128]:
        """Eq (16) evaluated at complex ``s`` (rad/s)."""
        p = self.params
        s = np.asarray(s, dtype=complex)
        return (
            p.canal_gain
            * p.canal_tau_long_s
            * s
            / ((1 + p.canal_tau_long_s * s) * (1 + p.canal_tau_short_s * s))
        )

    def otolith_tf(self, s: ArrayLike) -> NDArray[np.complex128]:
        """Eq (17) evaluated at complex ``s`` (rad/s)."""
        p = self.params
        s = np.asarray(s, dtype=complex)
        return (
            p.otolith_gain
            * (1 + p.otolith_tau_lead_s * s)
            / ((1 + p.otolith_tau_long_s * s) * (1 + p.otolith_tau_short_s * s))
        )

    # -- realisations ---------------------------------------------------------------------
    def _canal_siso(self) -> StateSpace:
        p = self.params
        tl, ts = p.canal_tau_long_s, p.canal_tau_short_s
        k = p.canal_gain * tl / (tl * ts)
        return StateSpace(*_second_order_modal((k, 0.0), (-1.0 / tl, -1.0 / ts)))

    def _otolith_siso(self) -> StateSpace:
        p = self.params
        ta, tl, ts = p.otolith_tau_lead_s, p.otolith_tau_long_s, p.otolith_tau_short_s
        k = p.otolith_gain / (tl * ts)
        return StateSpace(*_second_order_modal((k * ta, k), (-1.0 / tl, -1.0 / ts)))

    def tilt_augmented(self) -> StateSpace:
        """Eqs (20)-(21): the model driven by platform motion instead of specific force.

        States ``[otolith 6, canal 6, phi, theta, psi]``; inputs ``[a(3), w(3)]`` where ``a`` is
        the platform's translational acceleration deviation (m/s^2, aircraft axes) and ``w`` the
        platform's angular rate (rad/s, small-angle: Euler rates ~ body rates). The otoliths see
        ``a + B_bar (phi, theta, psi)``; outputs are the perceived specific-force *deviation*
        from 1 g and the perceived rate.
        """
        n = self.ss.n_states
        a = np.zeros((n + 3, n + 3))
        a[:n, :n] = self.ss.a
        a[:6, n:] = self.ss.b[:6, :3] @ TILT_MATRIX
        b = np.zeros((n + 3, 6))
        b[:n] = self.ss.b
        b[n:, 3:] = np.eye(3)
        c = np.zeros((6, n + 3))
        c[:, :n] = self.ss.c
        c[:3, n:] = self.ss.d[:3, :3] @ TILT_MATRIX
        return StateSpace(a, b, c, self.ss.d.copy())


DEFAULT_MODEL = VestibularModel()


@dataclass(frozen=True)
class Perceived:
    """Perceived motion time series.

    Attributes
    ----------
    f_mps2 : ndarray (N, 3)
        Perceived specific force, aircraft body axes (m/s^2).
    omega_rad_s : ndarray (N, 3)
        Perceived angular rate (rad/s).
    """

    f_mps2: F64
    omega_rad_s: F64

    @property
    def all6(self) -> F64:
        """(N, 6) in channel order surge, sway, heave, roll, pitch, yaw."""
        return np.hstack([self.f_mps2, self.omega_rad_s])


def perceive(
    f_mps2: ArrayLike,
    omega_rad_s: ArrayLike,
    dt_s: float,
    model: VestibularModel | None = None,
    adapted: bool = True,
) -> Perceived:
    """Turn a sampled specific force and angular rate into perceived motion.

    Parameters
    ----------
    f_mps2 : array_like (N, 3)
        Specific force at the head, aircraft body axes (m/s^2).
    omega_rad_s : array_like (N, 3)
        Angular rate at the head, body axes (rad/s).
    dt_s : float
        Uniform sample time (s); the input is held constant between samples (ZOH).
    model : VestibularModel, optional
        Defaults to the literature model.
    adapted : bool
        Start the filters in steady state for the first sample (a pilot in trimmed flight is
        adapted); ``False`` starts from zero state.

    Returns
    -------
    Perceived
    """
    f = np.asarray(f_mps2, dtype=float)
    w = np.asarray(omega_rad_s, dtype=float)
    if f.ndim != 2 or f.shape[1] != 3 or w.shape != f.shape:
        raise ValueError(f"f_mps2 and omega_rad_s must both be (N, 3), got {f.shape}, {w.shape}")
    if f.shape[0] == 0:
        return Perceived(np.zeros((0, 3)), np.zeros((0, 3)))
    u = np.hstack([f, w])
    if not np.all(np.isfinite(u)):
        raise ValueError("perceive: non-finite specific force or angular rate")
    sysd = (model or DEFAULT_MODEL).ss.discretize(dt_s)
    x0 = sysd.steady_state(u[0]) if adapted else None
    y = sysd.simulate(u, x0)
    return Perceived(y[:, :3], y[:, 3:])
