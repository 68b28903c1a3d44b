"""MuJoCo twin of the motion base: leg-length commands in, measured legs/pose/head IMU out.

The model is ``models/scene.xml`` (which includes ``models/stewart.xml``): a 6-UPS closed chain
with position/velocity servo actuators (mujoco ``pid``, inputs ``pos vel ff``). This module is the
boundary where MuJoCo's world frame (x fwd, y left, z up) is converted to the project's aircraft
convention (x fwd, y right, z down) via :mod:`stewart_twin.core.frames`.

Timing
------
Physics runs at ``dt_s`` (1 ms). Leg commands are typically updated at 100 Hz. Between updates
the servo setpoints are interpolated every physics step, as a motion controller's interpolator
does: the position setpoint follows ``p + v tau + a tau^2 / 2 + j tau^3 / 6`` from the last
command (``a`` and ``j`` estimated from consecutive velocity commands), and a new command is
handed over with a C1 cubic blend over ``command_blend_s`` instead of jumping. Without this a
100 Hz command stream either lags 5 ms (zero-order hold) or, with a first-order hold, makes 100 Hz
force ripple of several m/s^2 at the head. After ``mj_step`` MuJoCo's sensordata and ``xpos``
describe the state *before* the step while ``qpos``/``time`` are after it;
:meth:`StewartTwin.step` therefore calls ``mj_forward`` once after its last substep (with the
setpoints for the new time already applied) so that every field of the returned
:class:`TwinReading` refers to ``t_s`` and the reported acceleration is the one the next step
integrates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout
from numba import njit
from numpy.typing import ArrayLike, NDArray

from stewart_twin.core.constants import HEAD_OFFSET_AIRCRAFT_M
from stewart_twin.core.errors import SimulationError
from stewart_twin.core.frames import FLIP, aircraft_euler_of_world_matrix, vec_aircraft_to_world
from stewart_twin.core.numeric import all_finite
from stewart_twin.core.resources import MODELS_DIR
from stewart_twin.platform.kinematics import GEOMETRY

F64 = NDArray[np.float64]

N_LEGS = 6
LEG_ACTUATORS: tuple[str, ...] = tuple(f"leg_{i}" for i in range(1, N_LEGS + 1))
"""Actuator names, in leg order (same order as the kinematics' b_i / q_i)."""

HEAD_OFFSET_M: F64 = vec_aircraft_to_world(HEAD_OFFSET_AIRCRAFT_M)
"""Default pilot-head (IMU site) position in the platform frame, MuJoCo axes (x fwd, y left,
z up): :data:`stewart_twin.core.constants.HEAD_OFFSET_AIRCRAFT_M` in world axes (m). Matches
``head_imu`` in ``models/stewart.xml``."""
HEAD_OFFSET_M.setflags(write=False)

DEFAULT_MODEL: Path = MODELS_DIR / "scene.xml"

_CONSTRAINT_FAIL_M = 0.01  # a closed-chain error above this means the simulation broke


@dataclass(frozen=True)
class TwinReading:
    """Measured state of the twin at one instant (all fields refer to ``t_s``).

    Attributes
    ----------
    t_s : float
        Simulation time (s).
    leg_lengths_m : ndarray (6,)
        Joint-to-joint leg lengths (slide joint positions) (m).
    leg_vel_mps : ndarray (6,)
        Leg extension rates (m/s).
    pose : ndarray (6,)
        Platform frame pose relative to neutral, aircraft convention ``[x, y, z, roll, pitch,
        yaw]`` (m, rad), from the platform body frame (``xbody``, not its CoM).
    head_f_mps2 : ndarray (3,)
        Accelerometer (specific force) at the head, head frame, aircraft axes (m/s^2); at rest
        ``(0, 0, -g)``.
    head_omega_rad_s : ndarray (3,)
        Gyro at the head, body rates p, q, r, aircraft axes (rad/s).
    actuator_force_n : ndarray (6,)
        Actuator forces along the legs, positive extending (N).
    constraint_violation_m : float
        Largest rod-tip to platform-joint distance of the six equality connects (m).
    """

    t_s: float
    leg_lengths_m: F64
    leg_vel_mps: F64
    pose: F64
    head_f_mps2: F64
    head_omega_rad_s: F64
    actuator_force_n: F64
    constraint_violation_m: float


def _setpoint_basis(n_tab: int, n_blend: int, dt_s: float) -> F64:
    """Rows (7, n_tab) on the substeps k = 0..n_tab-1 after a command: ``tau, tau^2 / 2,
    tau^3 / 6`` and the hand-over's cubic Hermite weights ``h_e, h_v`` and their derivatives
    ``dh_e, dh_v`` (``s = k / n_blend``, at most 1; all zero without blending)."""
    k = np.arange(n_tab, dtype=float)
    tau = k * dt_s
    if n_blend > 1:
        sb = np.minimum(k / n_blend, 1.0)
        tb = n_blend * dt_s
        hermite = [
            2 * sb**3 - 3 * sb**2 + 1,
            tb * (sb**3 - 2 * sb**2 + sb),
            (6 * sb**2 - 6 * sb) / tb,
            3 * sb**2 - 4 * sb + 1,
        ]
    else:
        hermite = [np.zeros(n_tab)] * 4
    return np.stack([tau, 0.5 * tau**2, tau**3 / 6.0, *hermite])


@njit(cache=True)
def _fill_table(
    basis: F64,
    p: F64,
    v: F64,
    acc: F64,
    jerk: F64,
    e_pos: F64,
    e_vel: F64,
    with_acc: bool,
    with_jerk: bool,
    blend: bool,
    tp: F64,
    tv: F64,
) -> bool:
    """Set-point table after a command: position ``tp`` and velocity ``tv`` (n_tab, 6).

    ``p + v tau [+ a tau^2 / 2 [+ j tau^3 / 6]] [+ h_e e_pos + h_v e_vel]`` and its
    derivative, with ``basis`` rows ``tau, tau^2 / 2, tau^3 / 6, h_e, h_v, dh_e, dh_v``; the
    sums in this order, term by term. Returns whether the table is not constant.
    """
    moving = False
    for i in range(6):
        moving = moving or v[i] != 0.0 or (blend and (e_pos[i] != 0.0 or e_vel[i] != 0.0))
    for k in range(tp.shape[0]):
        tau, half_tau2, sixth_tau3 = basis[0, k], basis[1, k], basis[2, k]
        h_e, h_v, dh_e, dh_v = basis[3, k], basis[4, k], basis[5, k], basis[6, k]
        for i in range(6):
            x = tau * v[i] + p[i]
            xd = v[i]
            if with_acc:
                x += half_tau2 * acc[i]
                xd += tau * acc[i]
                if with_jerk:
                    x += sixth_tau3 * jerk[i]
                    xd += half_tau2 * jerk[i]
            if blend:
                x += h_e * e_pos[i] + h_v * e_vel[i]
                xd += dh_e * e_pos[i] + dh_v * e_vel[i]
            tp[k, i] = x
            tv[k, i] = xd
    return moving


@njit(cache=True)
def _check_command(pos: F64, vel: F64, lo: float, hi: float, vmax: float) -> int:
    """0 if the command is valid, else the first failed check (see ``_raise_bad_command``)."""
    for i in range(N_LEGS):
        if not math.isfinite(pos[i]):
            return 1
    for i in range(N_LEGS):
        if pos[i] < lo or pos[i] > hi:
            return 2
    for i in range(N_LEGS):
        if not math.isfinite(vel[i]):
            return 3
    for i in range(N_LEGS):
        if abs(vel[i]) > vmax + 1e-9:
            return 4
    return 0


@njit(cache=True)
def _command(
    pos: F64,
    vel: F64,
    has_vel: bool,
    span: float,
    has_prev_acc: bool,
    blend: bool,
    lo: F64,
    hi: F64,
    ctrl_pos: F64,
    ctrl_vel: F64,
    p: F64,
    v: F64,
    prev_acc: F64,
    basis: F64,
    tp: F64,
    tv: F64,
) -> int:
    """Take a command: the hand-over errors from the set-points in force (``ctrl_pos``,
    ``ctrl_vel``), the held command ``p`` (clipped to ``lo``/``hi``) and ``v``, the leg
    acceleration and jerk from the previous velocity command ``span`` s ago (0: none), and
    the set-point table (:func:`_fill_table`). Returns bit 0: the table moves, bit 1:
    ``prev_acc`` holds a backward difference."""
    e_pos = np.empty(N_LEGS)
    e_vel = np.empty(N_LEGS)
    acc = np.zeros(N_LEGS)
    jerk = np.zeros(N_LEGS)
    with_acc = has_vel and span > 0.0
    with_jerk = with_acc and has_prev_acc
    half_span = 0.5 * span
    for i in range(N_LEGS):
        e_pos[i] = ctrl_pos[i] - pos[i]
        p[i] = min(max(pos[i], lo[i]), hi[i])
        if has_vel:
            if with_acc:
                a_bd = (vel[i] - v[i]) / span
                if with_jerk:
                    jerk[i] = (a_bd - prev_acc[i]) / span
                    acc[i] = a_bd + half_span * jerk[i]
                else:
                    acc[i] = a_bd
                prev_acc[i] = a_bd
            v[i] = vel[i]
        else:
            v[i] = 0.0
        e_vel[i] = ctrl_vel[i] - v[i]
    moving = _fill_table(
        basis, p, v, acc, jerk, e_pos, e_vel, with_acc and blend, with_jerk and blend, blend, tp, tv
    )
    return int(moving) | (2 if with_acc else 0)


@njit(cache=True)
def _largest_gap(site_xpos: F64, tips: NDArray[np.int64], qsites: NDArray[np.int64]) -> float:
    """Largest distance (m) between paired sites ``tips[i]`` and ``qsites[i]``."""
    worst = 0.0
    for i in range(tips.size):
        a, b = site_xpos[tips[i]], site_xpos[qsites[i]]
        g0, g1, g2 = a[0] - b[0], a[1] - b[1], a[2] - b[2]
        worst = max(worst, g0 * g0 + g1 * g1 + g2 * g2)
    return math.sqrt(worst)


@njit(cache=True)
def _reading(
    xpos: F64,
    xmat: F64,
    neutral_z: float,
    site_xpos: F64,
    tips: NDArray[np.int64],
    qsites: NDArray[np.int64],
    sensordata: F64,
    accel: int,
    gyro: int,
    qpos: F64,
    qvel: F64,
    qadr: NDArray[np.int64],
    vadr: NDArray[np.int64],
    actuator_force: F64,
    act_ids: NDArray[np.int64],
    flip: F64,
) -> tuple[F64, F64, F64, F64, F64, F64, float]:
    """:class:`TwinReading` fields from MuJoCo's arrays, world axes (z up) turned into the
    aircraft convention (z down; ``flip`` is FLIP's diagonal): the platform pose relative to
    neutral, legs, leg rates, head accelerometer and gyro, actuator forces and the largest
    chain gap (:func:`_largest_gap`)."""
    pose = np.empty(6)
    pose[0], pose[1], pose[2] = xpos[0], -xpos[1], neutral_z - xpos[2]
    pose[3], pose[4], pose[5] = aircraft_euler_of_world_matrix(xmat)
    f = np.empty(3)
    w = np.empty(3)
    for i in range(3):
        f[i] = sensordata[accel + i] * flip[i]
        w[i] = sensordata[gyro + i] * flip[i]
    n = qadr.size
    legs, vel, force = np.empty(n), np.empty(n), np.empty(n)
    for i in range(n):
        legs[i] = qpos[qadr[i]]
        vel[i] = qvel[vadr[i]]
        force[i] = actuator_force[act_ids[i]]
    return pose, legs, vel, f, w, force, _largest_gap(site_xpos, tips, qsites)


class StewartTwin:
    """Closed-chain MuJoCo twin of the Stewart platform.

    Parameters
    ----------
    model_path : Path, optional
        MJCF file (default ``models/scene.xml``).
    head_offset_m : array_like (3,), optional
        Head/IMU site position in the platform frame, MuJoCo axes (x fwd, y left, z up) (m);
        default :data:`HEAD_OFFSET_M`.
    command_blend_s : float
        Command hand-over time (s), default 0.01 (one 100 Hz command period). A new command does
        not jump the servo setpoints: they follow a cubic Hermite from the setpoint (position and
        velocity) in force to the new command's trajectory ``p + v (t - t_cmd)``, which they join
        after ``command_blend_s`` and then follow exactly. This removes the 100 Hz force ripple a
        jumping setpoint causes (about 4 m/s^2 spikes at the head) without adding lag. Values
        ``<= dt_s`` disable blending (setpoints jump; use when commanding every physics step).

    Attributes
    ----------
    dt_s : float
        Physics timestep (s).
    head_offset_m : ndarray (3,)
        Head site offset in the platform frame, MuJoCo axes (m).
    head_offset_aircraft_m : ndarray (3,)
        The same offset in aircraft axes (z down) (m).
    force_range_n : ndarray (6, 2)
        Actuator force limits per leg (N).
    slew_limit_mps : ndarray (6,)
        Leg velocity limit: the servo's position-setpoint slew rate (m/s). Velocity commands are
        checked against it.
    leg_range_m : ndarray (6, 2)
        Leg-length command range (m) (the 1.3-1.9 m stroke).
    static_force_n : ndarray (6,)
        Force feed-forward of the ``home`` keyframe: the static hold forces at neutral (N).
    """

    def __init__(
        self,
        model_path: Path | None = None,
        head_offset_m: ArrayLike | None = None,
        command_blend_s: float = 0.01,
    ):
        path = Path(model_path) if model_path is not None else DEFAULT_MODEL
        if not path.is_file():
            raise FileNotFoundError(f"StewartTwin: model file not found: {path}")
        self.model = mujoco.MjModel.from_xml_path(str(path))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.dt_s: float = float(m.opt.timestep)

        act_ids = np.array([m.actuator(n).id for n in LEG_ACTUATORS])
        spec = m.actuator_ctrlspec[act_ids]
        want = int(mujoco.mjtCtrlInput.mjINPUT_POS | mujoco.mjtCtrlInput.mjINPUT_VEL)
        want |= int(mujoco.mjtCtrlInput.mjINPUT_FF)
        if not np.all(spec == want) or not np.all(m.actuator_ctrlnum[act_ids] == 3):
            raise ValueError(f"StewartTwin: leg actuators must be pid 'pos vel ff', got {spec}")
        adr = m.actuator_ctrladr[act_ids]
        self._ctrl_pos = adr.copy()
        self._ctrl_vel = adr + 1
        self._ctrl_ff = adr + 2
        stride = int(adr[1] - adr[0])
        if not np.all(np.diff(adr) == stride) or stride < 1:
            raise ValueError("StewartTwin: leg actuators' controls must be evenly interleaved")
        # Strided views into data.ctrl (made once: the MjData lives as long as the twin).
        self._ctrl_slice = slice(int(adr[0]), int(adr[-1]) + 1, stride)
        self._act_ids = act_ids
        self._act_adr = m.actuator_actadr[act_ids]
        slide = [m.joint(f"leg_{i}_slide") for i in range(1, N_LEGS + 1)]
        self._qadr = np.array([j.qposadr[0] for j in slide])
        self._vadr = np.array([j.dofadr[0] for j in slide])
        self._platform = m.body("platform").id
        self._head = m.site("head_imu").id
        self._accel = slice(m.sensor("head_accel").adr[0], m.sensor("head_accel").adr[0] + 3)
        self._gyro = slice(m.sensor("head_gyro").adr[0], m.sensor("head_gyro").adr[0] + 3)
        self._tips = np.array([m.site(f"leg_{i}_tip").id for i in range(1, N_LEGS + 1)])
        self._qsites = np.array([m.site(f"platform_joint_{i}").id for i in range(1, N_LEGS + 1)])
        self._key = m.keyframe("home").id
        self._dsbl_sensor = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        # FLIP's diagonal: FLIP @ v elementwise
        self._flip_diag = np.diag(FLIP).copy()

        self.force_range_n: F64 = m.actuator_forcerange[act_ids].copy()
        self.slew_limit_mps: F64 = m.actuator_dynprm[act_ids, 1].copy()
        self._slew = float(self.slew_limit_mps.min())
        self.leg_range_m: F64 = m.actuator_ctrlrange[self._ctrl_pos].copy()
        self.static_force_n: F64 = m.key_ctrl[self._key][self._ctrl_ff].copy()
        self._neutral_z = float(m.body_pos[self._platform][2])
        if abs(self._neutral_z - GEOMETRY.neutral_height_m) > 1e-9:
            raise ValueError(
                f"StewartTwin: model neutral height {self._neutral_z} m differs from the "
                f"kinematics' {GEOMETRY.neutral_height_m} m"
            )
        if head_offset_m is not None:
            off = np.asarray(head_offset_m, dtype=float)
            if off.shape != (3,) or not np.all(np.isfinite(off)) or np.any(np.abs(off) > 5.0):
                raise ValueError(
                    f"StewartTwin: head_offset_m must be 3 finite numbers, |.|<=5 m: {off}"
                )
            m.site_pos[self._head] = off
        self.head_offset_m: F64 = m.site_pos[self._head].copy()
        self.head_offset_aircraft_m: F64 = FLIP @ self.head_offset_m

        if not (np.isfinite(command_blend_s) and 0.0 <= command_blend_s <= 1.0):
            raise ValueError(
                f"StewartTwin: command_blend_s must be in [0, 1] s, got {command_blend_s}"
            )
        self.command_blend_s = float(command_blend_s)
        self._n_blend = int(round(self.command_blend_s / self.dt_s))
        n_tab = max(2 * self._n_blend, 1) + 1
        self._prev_vel_t: float | None = None
        self._prev_acc = np.zeros(N_LEGS)  # the last backward-difference leg acceleration
        self._has_prev_acc = False
        self._zero6 = np.zeros(N_LEGS)
        self._basis = _setpoint_basis(n_tab, self._n_blend, self.dt_s)
        # The control schedule: one full ``data.ctrl`` row per substep after a command (position
        # and velocity setpoints from the hand-over/extrapolation table, the force feed-forward
        # as in force), handed to MuJoCo's rollout so the substeps run without Python.
        sl = self._ctrl_slice
        vel_sl = slice(sl.start + 1, sl.stop + 1, sl.step)
        self._sched = np.zeros((n_tab, m.nu))
        self._tab_pos = self._sched[:, sl]
        self._tab_vel = self._sched[:, vel_sl]
        self._k = 0  # substeps since the last command
        self._moving = False  # the setpoint table is not constant
        self._cmd_pos = np.zeros(N_LEGS)
        self._cmd_vel = np.zeros(N_LEGS)
        self._ctrl_pos_view = self.data.ctrl[sl]
        self._ctrl_vel_view = self.data.ctrl[vel_sl]
        self._rollout = rollout.Rollout(nthread=0)
        self._state_spec = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
        self._state0 = np.empty((1, mujoco.mj_stateSize(m, self._state_spec)))
        self._warm0 = np.empty((1, m.nv))
        self._rollout_out: dict[int, tuple[F64, F64]] = {}
        self._platform_xpos = self.data.xpos[self._platform]
        self._platform_xmat = self.data.xmat[self._platform]
        self._warning_counts = self.data.warning.number  # views into the data, made once
        self._qpos = self.data.qpos
        d = self.data
        self._opt = m.opt
        self._ctrl = d.ctrl
        self._warmstart = d.qacc_warmstart
        self._state0_row = self._state0[0]
        self._views = (d.site_xpos, d.sensordata, d.qvel, d.actuator_force)
        self._lo = self.leg_range_m[:, 0].copy()
        self._hi = self.leg_range_m[:, 1].copy()
        self._warn_total = 0
        self.reset()

    # -- state ------------------------------------------------------------------------------

    def reset(self) -> TwinReading:
        """Reset to the ``home`` keyframe (neutral, at rest, statically balanced)."""
        m, d = self.model, self.data
        mujoco.mj_resetDataKeyframe(m, d, self._key)
        # The slew-limited setpoint state must start at the current leg lengths.
        d.act[self._act_adr] = d.qpos[self._qadr]
        self._cmd_pos[:] = d.ctrl[self._ctrl_pos]
        self._cmd_vel[:] = 0.0
        self._sched[:] = d.ctrl
        self._k = 0
        self._moving = False
        self._prev_vel_t = None
        self._has_prev_acc = False
        mujoco.mj_forward(m, d)
        self._warn_total = self._warnings()
        return self.read()

    def set_leg_commands(
        self,
        lengths_m: ArrayLike,
        vel_mps: ArrayLike | None = None,
        force_ff_n: ArrayLike | None = None,
    ) -> None:
        """Set the six leg-length setpoints (m), optional velocity setpoints (m/s) and force
        feed-forward (N; default :attr:`static_force_n`, the neutral gravity load).

        Raises
        ------
        ValueError
            Non-finite values, wrong shape, lengths outside :attr:`leg_range_m` or velocities
            beyond :attr:`slew_limit_mps` (by more than 1e-9), forces outside
            :attr:`force_range_n`.
        """
        pos = np.asarray(lengths_m, dtype=float)
        if pos.shape != (N_LEGS,):
            raise ValueError(f"set_leg_commands: lengths_m must be 6 finite numbers, got {pos!r}")
        vel = None if vel_mps is None else np.asarray(vel_mps, dtype=float)
        if vel is not None and vel.shape != (N_LEGS,):
            raise ValueError(f"set_leg_commands: vel_mps must be 6 finite numbers, got {vel!r}")
        has_vel = vel is not None
        if has_vel:
            code = _check_command(pos, vel, self._lo[0] - 1e-9, self._hi[0] + 1e-9, self._slew)
        else:
            code = _check_command(pos, self._zero6, self._lo[0] - 1e-9, self._hi[0] + 1e-9, 1.0)
        if code:
            self._raise_bad_command(code, pos, vel)
        d = self.data
        if force_ff_n is not None:
            ff = np.asarray(force_ff_n, dtype=float)
            fr = self.force_range_n
            if ff.shape != (N_LEGS,) or not np.all(np.isfinite(ff)):
                raise ValueError(f"set_leg_commands: force_ff_n must be 6 finite numbers: {ff!r}")
            if np.any(ff < fr[:, 0]) or np.any(ff > fr[:, 1]):
                raise ValueError(f"set_leg_commands: force_ff_n outside {fr[0]} N: {ff!r}")
            d.ctrl[self._ctrl_ff] = ff
            self._sched[:, self._ctrl_ff] = ff
        # Leg acceleration estimated from consecutive velocity commands, so that the
        # extrapolation between commands is second order (error ~ jerk T^3, not a T^2 / 2).
        # The backward difference is the acceleration half an interval ago; a jerk estimate
        # from the previous one brings it to now and continues it (third-order hold).
        t_now = d.time
        span = 0.0
        if has_vel and self._prev_vel_t is not None and t_now - self._prev_vel_t > 0.5 * self.dt_s:
            span = t_now - self._prev_vel_t
        flags = _command(
            pos,
            vel if has_vel else self._zero6,
            has_vel,
            span,
            self._has_prev_acc,
            self._n_blend > 1,
            self._lo,
            self._hi,
            self._ctrl_pos_view,
            self._ctrl_vel_view,
            self._cmd_pos,
            self._cmd_vel,
            self._prev_acc,
            self._basis,
            self._tab_pos,
            self._tab_vel,
        )
        self._moving = bool(flags & 1)
        self._has_prev_acc = bool(flags & 2)
        self._prev_vel_t = t_now if has_vel else None
        self._k = 0
        self._ctrl_pos_view[:] = self._tab_pos[0]
        self._ctrl_vel_view[:] = self._tab_vel[0]

    def _raise_bad_command(self, code: int, pos: F64, vel: F64 | None) -> None:
        """The one-line error of a :func:`_check_command` failure."""
        if code == 1:
            raise ValueError(f"set_leg_commands: lengths_m must be 6 finite numbers, got {pos!r}")
        if code == 2:
            raise ValueError(
                f"set_leg_commands: lengths_m {np.array2string(pos, precision=4)} outside the "
                f"stroke [{self._lo[0]}, {self._hi[0]}] m"
            )
        if code == 3:
            raise ValueError(f"set_leg_commands: vel_mps must be 6 finite numbers, got {vel!r}")
        raise ValueError(
            f"set_leg_commands: vel_mps {np.array2string(vel, precision=3)} beyond the "
            f"slew limit +-{self.slew_limit_mps[0]} m/s"
        )

    def step(self, n_steps: int = 1) -> TwinReading:
        """Advance ``n_steps`` physics steps and return the reading at the new time.

        Raises
        ------
        SimulationError
            On any MuJoCo warning (instability, solver trouble), non-finite state, or a
            closed-chain violation above 10 mm.
        """
        if n_steps < 1:
            raise ValueError(f"step: n_steps must be >= 1, got {n_steps}")
        m, d = self.model, self.data
        # Sensors are evaluated once, by the mj_forward below, not in every substep: they do not
        # feed back into the dynamics, so the substeps need not pay for them.
        opt = self._opt
        opt.disableflags |= self._dsbl_sensor
        try:
            if self._moving:
                # Setpoints from the precomputed hand-over/extrapolation schedule (see
                # ``command_blend_s``): substep j runs with row k + j, and the row for the new
                # time is applied at the end so that mj_forward below (and the next substep) see
                # the same actuator forces. MuJoCo clamps the position control to ctrlrange.
                k0 = self._k
                k1 = k0 + n_steps
                ctrl = self._sched if k1 < len(self._sched) else self._schedule(k0, k1 + 1)
                if ctrl is not self._sched:
                    k0, k1 = 0, n_steps
                base = 0  # rollout restarts the data (warnings included) from its state
                self._run_schedule(ctrl[k0:k1], n_steps)
                self._ctrl[:] = ctrl[k1]
                self._k += n_steps
            else:
                base = self._warn_total
                mujoco.mj_step(m, d, n_steps)
        finally:
            opt.disableflags &= ~self._dsbl_sensor
        total = self._warnings()
        if total != base:
            self._warn_total = total
            counts = d.warning.number
            names = [mujoco.mjtWarning(i).name for i in range(len(counts)) if counts[i]]
            raise SimulationError(f"MuJoCo warning(s) at t = {d.time:.4f} s: {', '.join(names)}")
        if not all_finite(self._qpos):
            raise SimulationError(f"non-finite state at t = {d.time:.4f} s")
        self._warn_total = total
        mujoco.mj_forward(m, d)
        r = self.read()
        if r.constraint_violation_m > _CONSTRAINT_FAIL_M:
            raise SimulationError(
                f"closed chain broken at t = {d.time:.4f} s: "
                f"{r.constraint_violation_m * 1e3:.1f} mm connect error"
            )
        return r

    def read(self) -> TwinReading:
        """The current measured state (consistent with ``data.time`` after reset/step)."""
        site_xpos, sensordata, qvel, actuator_force = self._views
        pose, legs, vel, f, w, force, gap = _reading(
            self._platform_xpos,
            self._platform_xmat,
            self._neutral_z,
            site_xpos,
            self._tips,
            self._qsites,
            sensordata,
            self._accel.start,
            self._gyro.start,
            self._qpos,
            qvel,
            self._qadr,
            self._vadr,
            actuator_force,
            self._act_ids,
            self._flip_diag,
        )
        return TwinReading(float(self.data.time), legs, vel, pose, f, w, force, gap)

    def _schedule(self, k0: int, k1: int) -> F64:
        """Control rows for substeps ``k0 .. k1 - 1`` after the command, past the table's end
        continued linearly from its last row (no new command for a while)."""
        n_tab = len(self._sched)
        out = np.empty((k1 - k0, self._sched.shape[1]))
        inside = max(min(k1, n_tab) - k0, 0)
        out[:inside] = self._sched[k0 : k0 + inside]
        ks = np.arange(k0 + inside, k1)
        if ks.size:
            out[inside:] = self._sched[-1]
            ext = self._ctrl_slice
            tau = ((ks - n_tab + 1) * self.dt_s)[:, None]
            out[inside:, ext] = self._tab_pos[-1] + self._tab_vel[-1] * tau
        return out

    def _run_schedule(self, ctrl: F64, n_steps: int) -> None:
        """``n_steps`` physics steps with control row ``ctrl[j]`` in step ``j``, in MuJoCo."""
        m, d = self.model, self.data
        bufs = self._rollout_out.get(n_steps)
        if bufs is None:
            bufs = (
                np.empty((1, n_steps, self._state0.shape[1])),
                np.empty((1, n_steps, max(m.nsensordata, 1))),
            )
            self._rollout_out[n_steps] = bufs
        mujoco.mj_getState(m, d, self._state0_row, self._state_spec)
        self._warm0[0] = self._warmstart
        self._rollout.rollout(
            [m],
            [d],
            self._state0,
            ctrl[None],
            skip_checks=True,
            nstep=n_steps,
            initial_warmstart=self._warm0,
            state=bufs[0],
            sensordata=bufs[1],
        )

    def _warnings(self) -> int:
        return sum(self._warning_counts.tolist())
