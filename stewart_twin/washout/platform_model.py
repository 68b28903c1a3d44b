"""Prediction model of the MPC washout: platform double integrators in series with perception.

Seed paper eq 22: the platform's six degrees of freedom (surge, sway, heave, roll, pitch, yaw;
aircraft convention, relative to neutral) driven by their accelerations, in series with the
vestibular model of :mod:`stewart_twin.perception.vestibular` (the very same ``VestibularModel.ss``
object, not a copy of its transfer functions).

State ``x`` (24) = ``[pos (6), vel (6), otolith (6), canal (6)]``; input ``u`` (6) = platform
accelerations (m/s^2, rad/s^2); output ``y`` (6) = perceived specific-force *deviation from 1 g*
(3, m/s^2) and perceived angular rate (3, rad/s).

The otoliths see ``a + alpha x r_head + B_bar (phi, theta, psi)`` (eq 20: the translational
acceleration deviation plus gravity tilted into the head frame, small-angle, :data:`TILT_MATRIX`,
plus the lever-arm acceleration of the pilot's head, which sits ``r_head`` =
:data:`HEAD_OFFSET_AIRCRAFT_M` (1 m above the platform centre) from the point the pose refers to:
the angular acceleration ``alpha`` of the platform, an *input* of this model, gives the head the
linear specific force ``alpha x r_head``, a feed-through of the angular-acceleration inputs into the
otolith input; the centripetal term ``omega x (omega x r)`` is second order and neglected). Without
that term the MPC would plan rotations whose head acceleration shows up as surge / sway false cues
in the twin (docs/design-notes.md); the canals see the rotational rates ``(phi_dot, theta_dot,
psi_dot)`` (small angle: Euler rates ~ body rates, as the paper assumes below eq 18). The model is
linear, so the MPC's perceived simulator motion is exact for the linear model and a small-angle
approximation of the real platform.

Discretisation goes through :meth:`StateSpace.discretize` (one ZOH code path for the whole
project). The prediction grid may be non-uniform (first interval = control period, then a
coarser step), so each distinct interval length is discretised once and cached.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stewart_twin.core.constants import HEAD_OFFSET_AIRCRAFT_M
from stewart_twin.perception.vestibular import (
    DEFAULT_MODEL,
    TILT_MATRIX,
    DiscreteStateSpace,
    StateSpace,
    VestibularModel,
)

F64 = NDArray[np.float64]

N_DOF = 6
POS = slice(0, 6)
"""State slice of the pose (m, m, m, rad, rad, rad)."""
VEL = slice(6, 12)
"""State slice of the pose rates (m/s, rad/s)."""
VES = slice(12, 24)
"""State slice of the vestibular filters (otolith 6, canal 6)."""
N_STATES = 24


def lever_arm_matrix(head_offset_m: ArrayLike = HEAD_OFFSET_AIRCRAFT_M) -> F64:
    """``L`` (3, 3) with ``alpha x r = L alpha``: head specific force per angular acceleration.

    ``alpha x r = -r x alpha = -[r]_x alpha``; for ``r = (0, 0, -h)`` it gives surge
    ``-h alpha_y`` and sway ``+h alpha_x`` (small angle: Euler accelerations ~ body ones).
    """
    r = np.asarray(head_offset_m, dtype=float)
    if r.shape != (3,) or not np.all(np.isfinite(r)):
        raise ValueError(f"head_offset_m must be 3 finite numbers, got {head_offset_m!r}")
    skew = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
    return -skew


def platform_vestibular_model(
    vestibular: VestibularModel | None = None,
    head_offset_m: ArrayLike = HEAD_OFFSET_AIRCRAFT_M,
) -> StateSpace:
    """Continuous-time eq-22 model: double integrators in series with ``vestibular.ss``.

    Parameters
    ----------
    vestibular : VestibularModel, optional
        The perception model (default: the literature model ``DEFAULT_MODEL``).
    head_offset_m : 3 floats
        Head position relative to the platform centre, aircraft axes (m); its lever-arm
        specific force ``alpha x r`` enters the otoliths. ``(0, 0, 0)`` models the perception at
        the platform centre.

    Returns
    -------
    StateSpace
        24 states (``[pos, vel, otolith, canal]``), 6 inputs (accelerations), 6 outputs
        (perceived specific-force deviation, perceived rate).
    """
    ves = (vestibular or DEFAULT_MODEL).ss
    if ves.n_states != 12 or ves.b.shape[1] != 6 or ves.c.shape[0] != 6:
        raise ValueError("platform_vestibular_model: expected a 12-state, 6-in/6-out model")
    # Vestibular input z = Cz [pos; vel] + Dz u: f_dev = a + B_bar angles, w = angle rates.
    cz = np.zeros((6, 12))
    cz[:3, 3:6] = TILT_MATRIX
    cz[3:, 9:12] = np.eye(3)
    dz = np.zeros((6, 6))
    dz[:3, :3] = np.eye(3)
    dz[:3, 3:6] = lever_arm_matrix(head_offset_m)
    a = np.zeros((N_STATES, N_STATES))
    a[POS, VEL] = np.eye(6)
    a[VES, :12] = ves.b @ cz
    a[VES, VES] = ves.a
    b = np.zeros((N_STATES, 6))
    b[VEL] = np.eye(6)
    b[VES] = ves.b @ dz
    c = np.hstack([ves.d @ cz, ves.c])
    d = ves.d @ dz
    return StateSpace(a, b, c, d)


@dataclass(frozen=True)
class PredictionGrid:
    """A (possibly non-uniform) prediction grid with move blocking.

    Attributes
    ----------
    intervals_s : ndarray (N,)
        Length of each prediction interval (s); grid point ``k`` (1..N) ends interval ``k-1``.
    move_of_interval : ndarray (N,) of int
        Index of the input move held over each interval (non-decreasing, starts at 0).
    """

    intervals_s: F64
    move_of_interval: NDArray[np.int64]

    def __post_init__(self) -> None:
        iv = np.asarray(self.intervals_s, dtype=float)
        mv = np.asarray(self.move_of_interval, dtype=np.int64)
        if iv.ndim != 1 or iv.size == 0 or not np.all(np.isfinite(iv)) or np.any(iv <= 0):
            raise ValueError("PredictionGrid.intervals_s must be a non-empty list of > 0 numbers")
        if mv.shape != iv.shape or mv[0] != 0 or np.any(np.diff(mv) < 0) or np.any(np.diff(mv) > 1):
            raise ValueError("PredictionGrid.move_of_interval must start at 0 and step by 0 or 1")
        iv.setflags(write=False)
        mv.setflags(write=False)
        object.__setattr__(self, "intervals_s", iv)
        object.__setattr__(self, "move_of_interval", mv)

    @property
    def n_points(self) -> int:
        """Number of prediction intervals (= grid points after t0)."""
        return int(self.intervals_s.size)

    @property
    def n_moves(self) -> int:
        """Number of distinct input moves (control horizon)."""
        return int(self.move_of_interval[-1]) + 1

    @property
    def times_s(self) -> F64:
        """Times of grid points 1..N after the present (s)."""
        return np.cumsum(self.intervals_s)

    @property
    def horizon_s(self) -> float:
        """Total prediction horizon (s)."""
        return float(np.sum(self.intervals_s))

    def move_at(self, tau_s: float) -> int | None:
        """Move index active at time ``tau_s`` after the plan's start (None past the horizon)."""
        edges = np.concatenate([[0.0], self.times_s])
        k = int(np.searchsorted(edges, tau_s + 1e-12, side="right")) - 1
        if k < 0 or k >= self.n_points:
            return None
        return int(self.move_of_interval[k])

    @staticmethod
    def make(
        first_s: float,
        step_s: float,
        horizon_s: float,
        n_moves: int,
        growth: float = 1.6,
        n_fine: int = 1,
    ) -> PredictionGrid:
        """``n_fine`` intervals of ``first_s`` (the control period), then ``step_s`` to the horizon.

        Each fine interval has its own move (the first one is the input that gets applied; the
        second is where the next period starts, so constraining it keeps the next problem
        feasible); the remaining ``n_moves - n_fine`` moves block the coarse intervals with
        lengths growing along the horizon (edges ``~ (i / M)^growth``): fine resolution where
        the plan is acted on, coarse where it only keeps the future feasible.
        """
        if not (0 < first_s <= step_s):
            raise ValueError(f"need 0 < first_s <= step_s, got {first_s}, {step_s}")
        if n_fine < 1:
            raise ValueError(f"n_fine must be >= 1, got {n_fine}")
        n_rest = max(1, int(round((horizon_s - n_fine * first_s) / step_s)))
        m = n_moves - n_fine
        if not (1 <= m <= n_rest):
            raise ValueError(
                f"n_moves must be in [{n_fine + 1}, {n_rest + n_fine}] for this grid, got {n_moves}"
            )
        edges = np.round(n_rest * (np.arange(m + 1) / m) ** growth).astype(int)
        for i in range(1, m + 1):  # strictly increasing, last edge = n_rest
            edges[i] = max(edges[i], edges[i - 1] + 1)
        for i in range(m - 1, -1, -1):
            edges[i] = min(edges[i], edges[i + 1] - 1)
        edges[-1] = n_rest
        mv = np.zeros(n_fine + n_rest, dtype=np.int64)
        mv[:n_fine] = np.arange(n_fine)
        for i in range(m):
            mv[n_fine + edges[i] : n_fine + edges[i + 1]] = n_fine + i
        return PredictionGrid(np.array([first_s] * n_fine + [step_s] * n_rest), mv)


def discretize_grid(sys: StateSpace, intervals_s: Sequence[float]) -> list[DiscreteStateSpace]:
    """ZOH models for every interval, each distinct length discretised once."""
    cache: dict[float, DiscreteStateSpace] = {}
    out = []
    for dt in intervals_s:
        key = float(dt)
        if key not in cache:
            cache[key] = sys.discretize(key)
        out.append(cache[key])
    return out


@dataclass(frozen=True)
class CondensedPrediction:
    """States at the grid points as affine functions of the present state and the moves.

    ``x_k = phi[k-1] @ x0 + gam[k-1] @ U`` for grid points ``k = 1..N``, with ``U`` the moves
    stacked ``[u_move0 (6), u_move1 (6), ...]``.

    Attributes
    ----------
    grid : PredictionGrid
    phi : ndarray (N, n_x, n_x)
    gam : ndarray (N, n_x, 6 * n_moves)
    c, d : ndarray
        Output matrices of the model (``y = C x + D u``).
    steps : list of DiscreteStateSpace
        Per-interval discrete models.
    """

    grid: PredictionGrid
    phi: F64
    gam: F64
    c: F64
    d: F64
    steps: list[DiscreteStateSpace]

    @property
    def n_u(self) -> int:
        """Number of decision variables."""
        return int(self.gam.shape[2])

    def expand(self, moves: F64) -> F64:
        """Per-interval inputs (N, 6) for stacked moves (6 n_moves,)."""
        return np.asarray(moves).reshape(-1, N_DOF)[self.grid.move_of_interval]

    def predict(self, x0: F64, moves: F64) -> F64:
        """Predicted states at grid points 1..N, shape (N, n_x)."""
        return self.phi @ x0 + self.gam @ moves


def condense(sys: StateSpace, grid: PredictionGrid) -> CondensedPrediction:
    """Condense the model over ``grid`` (exact ZOH per interval, inputs blocked into moves)."""
    if np.any(np.abs(sys.d) > 0.0):
        raise ValueError("condense: the model must be strictly proper (D = 0)")
    steps = discretize_grid(sys, grid.intervals_s)
    n, m = sys.b.shape
    n_u = m * grid.n_moves
    phi = np.empty((grid.n_points, n, n))
    gam = np.empty((grid.n_points, n, n_u))
    p = np.eye(n)
    g = np.zeros((n, n_u))
    for k, st in enumerate(steps):
        j = int(grid.move_of_interval[k])
        p = st.a @ p
        g = st.a @ g
        g[:, m * j : m * (j + 1)] += st.b
        phi[k] = p
        gam[k] = g
    return CondensedPrediction(grid, phi, gam, sys.c.copy(), sys.d.copy(), steps)


def simulate(steps: Sequence[DiscreteStateSpace], x0: F64, inputs: F64) -> F64:
    """Forward simulation over per-interval models: states after each interval (N, n_x)."""
    x = np.array(x0, dtype=float)
    out = np.empty((len(steps), x.size))
    for k, st in enumerate(steps):
        x = st.a @ x + st.b @ inputs[k]
        out[k] = x
    return out


def linear_platform_cues(
    pose: F64, vel: F64, acc: F64, head_offset_m: ArrayLike = HEAD_OFFSET_AIRCRAFT_M
) -> tuple[F64, F64]:
    """Specific force and rate a pose-command series implies under this (small-angle) model.

    ``f = (0, 0, -g) + acc[:, :3] + L acc[:, 3:] + B_bar pose[:, 3:]`` (``L`` the head lever
    arm, :func:`lever_arm_matrix`) and ``omega = vel[:, 3:]`` (Euler rates taken as body
    rates), shapes (N, 3) each: what the MPC's prediction model assumes, used to score any
    washout's commands on the linear model.
    """
    p, v, a = (np.asarray(x, dtype=float) for x in (pose, vel, acc))
    f = a[:, :3] + a[:, 3:] @ lever_arm_matrix(head_offset_m).T + p[:, 3:] @ TILT_MATRIX.T
    f[:, 2] -= 9.80665
    return f, v[:, 3:].copy()


def run_washout(washout: object, f_mps2: F64, omega_rad_s: F64, t_s: F64) -> tuple[F64, F64, F64]:
    """Step any :class:`~stewart_twin.washout.base.Washout` through a cue series.

    Returns pose, vel, acc (N, 6) each; ``reset`` with the first sample, then one ``step``
    per sample (the first included).
    """
    from stewart_twin.cues.base import CueSample  # noqa: PLC0415

    n = len(t_s)
    out = np.empty((3, n, 6))
    washout.reset(CueSample(float(t_s[0]), f_mps2[0], omega_rad_s[0]))
    for k in range(n):
        c = washout.step(CueSample(float(t_s[k]), f_mps2[k], omega_rad_s[k]))
        out[0, k], out[1, k], out[2, k] = c.pose, c.vel, c.acc
    return out[0], out[1], out[2]
