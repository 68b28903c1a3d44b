"""ICAO Objective Motion Cueing Test (OMCT) of a washout, measured on the whole closed loop.

The OMCT (ICAO Doc 9625 Ed. 4, Attachment F, "frequency-domain motion cueing system performance
test"; R. Hosman and S. Advani, "Design and evaluation of the objective motion cueing test and
criterion", The Aeronautical Journal 120(1227), 2016) characterises the *complete* motion cueing
system - motion drive algorithm (washout), actuator extension transformation, platform dynamics
- by its frequency response from the aircraft motion at the pilot reference point to the
simulator motion at the same point. Here that is washout + safety layer + inverse kinematics +
the MuJoCo twin + the head IMU (:mod:`stewart_twin.loop`), or any other *chain* (a callable
``AircraftCues -> ChainOutput``) such as a pure linear filter in the tests.

References
----------
* C. Seehof, U. Durak, H. Duda, "Objective Motion Cueing Test - Experiences of a New User", AIAA
  MST conference 2014, DLR: https://studylib.net/doc/18714418/objective-motion-cueing-test---elib
  (also https://vdocuments.mx/objective-motion-cueing-test-experiences-of-a-new-user.html)
* O. Stroosma, M.M. van Paassen, M. Mulder, R. Hosman, S.K. Advani, "Applying the Objective Motion
  Cueing Test to a Classical Washout Algorithm", AIAA 2013-4834:
  https://scribd.com/document/466555519/14-Applying-the-Objective-Motion-Cueing-Tes
* R. Hosman, S. Advani (2016), abstract and nomenclature: https://cambridge.org/core/journals/
  aeronautical-journal/article/abs/design-and-evaluation-of-the-objective-motion-cueing-test-and-
  criterion/DCB3FF65F3E7F0D1BCD0B185D6865E15

The test concept is the standard's (one sinusoidal input at the pilot reference point per
test, output measured at the same point, gain and phase at 12 log-spaced frequencies). **The
standard's input-amplitude table and fidelity boundaries are not reproduced**: the amplitudes
below are this project's own choice (inside the platform's limits) and no boundary is drawn
unless the user supplies one (``--boundaries FILE``, see :mod:`stewart_twin.analysis.omct_io`).

The ten tests
-------------
Six excitation runs per frequency feed the ten tests; as in the standard, each cross-coupling or
tilt test reads a second output of a direct test's run (so it has exactly that test's input):

====  ===========================  =========  =====================================  ==========
test  name                         run        transfer function (sim / aircraft)     gain unit
====  ===========================  =========  =====================================  ==========
1     pitch rate -> pitch rate     pitch      q_sim / q_ac                           -
2     roll rate -> roll rate       roll       p_sim / p_ac                           -
3     yaw rate -> yaw rate         yaw        r_sim / r_ac                           -
4     surge f -> surge f           surge      f_x,sim / f_x,ac                       -
5     sway f -> sway f             sway       f_y,sim / f_y,ac                       -
6     heave f -> heave f           heave      f_z,sim / f_z,ac                       -
7     pitch -> surge f (cross)     pitch      f_x,sim / theta_ac                     m/s^2/rad
8     roll -> sway f (cross)       roll       f_y,sim / phi_ac                       m/s^2/rad
9     surge f -> pitch (tilt)      surge      theta_sim / f_x,ac                     rad/(m/s^2)
10    sway f -> roll (tilt)        sway       phi_sim / f_y,ac                       rad/(m/s^2)
====  ===========================  =========  =====================================  ==========

``theta_ac = q_ac / (j w)`` is the aircraft attitude of the rotational input and
``theta_sim = q_sim / (j w)`` the simulator attitude recovered from the measured head rate, so
test 9's low-frequency asymptote for an ideal tilt coordination is ``1/g`` (tilt angle per unit
specific force, phase 0) and test 7's value for an uncompensated tilt is ``g`` (phase 0). Signs
are the physical ones of the aircraft convention (:mod:`stewart_twin.core.frames`): a right roll
``phi > 0`` gives ``f_y = -g sin(phi)``, so tests 8 and 10 sit near 180 deg when the cross
talk is the gravity tilt. Phases are unwrapped along frequency.

Input definitions (the pilot reference point is the head IMU site)
------------------------------------------------------------------
* Rotational runs (pitch, roll, yaw): the aircraft rotates sinusoidally about the pilot reference
  point, ``angle(t) = w(t) A sin(w t)`` about one body axis from wings level; the body rate is its
  exact derivative (single-axis rotation from level, so body rate = Euler rate) and the reference
  point does not translate. As in the OMCT the aircraft *specific force at the reference point
  stays at its trimmed value* ``(0, 0, -g)`` during the rotation (the rotational and translational
  inputs are excited separately; tests 7-8 then measure the simulator's false specific force due
  to the rotation). ``OmctConfig.rotation_specific_force="gravity"`` instead feeds the specific
  force of a rotation in a gravity field, ``-R^T (0,0,g)``, for comparison.
* Translational runs (surge, sway, heave): the aircraft translates sinusoidally along one body
  axis without rotating: ``f(t) = (0, 0, -g) + w(t) A sin(w t) e_k``, rates zero.
* ``w(t)`` is a raised-cosine fade-in over the first half of the settling time (it only shortens
  the start transient; the fit window starts after it).

Input amplitudes (own choice, not the standard's table)
-------------------------------------------------------
Chosen to stay in the linear region (no safety-layer or rate-limiter action, platform well
inside Table 4 and the rod stroke) while keeping a good signal-to-noise ratio, see
:class:`OmctAmplitudes`:

* rotation: ``A = min(5 deg, 10 deg/s / w, 40 deg/s^2 / w^2)``: 5 deg up to 1.585 rad/s, then
  3.98, 2.51, 1.00, 0.40, 0.16 deg at 2.512 ... 15.85 rad/s (aircraft rate <= 10 deg/s,
  aircraft angular acceleration <= 40 deg/s^2, vs the platform's 30-40 deg/s and 100 deg/s^2);
* specific force: heave ``0.5 m/s^2`` at every frequency; surge and sway
  ``A = min(0.5 m/s^2, g * 2.5 deg/s / w)``, i.e. 0.5 m/s^2 up to 0.631 rad/s, then 0.428, 0.270,
  0.170, 0.107, 0.068, 0.043, 0.027 m/s^2 at 1.0 ... 15.85 rad/s: a *full* tilt coordination of
  that input (tilt ``A/g``) would rotate at most 2.5 deg/s, below the 3.0/3.6 deg/s Table 1
  thresholds at which the classical washout rate-limits its tilt, so the test stays linear.
  (Aircraft translation is 50 m at 0.1 rad/s, which the washout's high-pass removes.)

Measurement
-----------
The run lasts ``settle + measure`` seconds: ``settle = max(settle_periods * T, settle_min_s)``
(default one period, at least 15 s, so that the washout's sub-1 rad/s modes have decayed at the
high frequencies), ``measure = n * T`` with ``n = max(measure_periods, ceil(measure_min_s / T))``
(default at least 2 periods and 10 s). Input and output are fitted by least squares with
``a sin(w t) + b cos(w t) + c`` over the last ``n`` whole periods; gain and phase are those of the
ratio of the complex amplitudes ``a + j b``. The 0.1 rad/s runs thus take 188 s of simulated
time; a full OMCT is 6 runs x 12 frequencies, independent tasks of the batch engine
(:func:`run_omct`, :class:`stewart_twin.batch.engine.Engine`: local worker processes or a Dask
cluster). Each run also reports the fit's relative residual (a large value flags
nonlinearity, saturation or noise).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stewart_twin.batch.engine import Engine
from stewart_twin.core.frames import GRAVITY_MPS2, gravity_specific_force_body
from stewart_twin.cues import AircraftCues

F64 = NDArray[np.float64]

OMCT_FREQUENCIES_RAD_S: tuple[float, ...] = (
    0.100,
    0.158,
    0.251,
    0.398,
    0.631,
    1.000,
    1.585,
    2.512,
    3.981,
    6.310,
    10.0,
    15.85,
)
"""The twelve OMCT test frequencies (rad/s), 10^(k/5) for k = -5 ... 6."""

EXCITATIONS: tuple[str, ...] = ("pitch", "roll", "yaw", "surge", "sway", "heave")
"""The six excitation runs (per frequency) that feed the ten tests."""

_ROT_AXIS = {"roll": 0, "pitch": 1, "yaw": 2}
_TRANS_AXIS = {"surge": 0, "sway": 1, "heave": 2}

InputQuantity = Literal["rate", "angle", "specific_force"]
OutputQuantity = Literal["rate", "angle", "specific_force"]


@dataclass(frozen=True)
class OmctTest:
    """Definition of one OMCT test: which run, which input quantity, which output.

    Attributes
    ----------
    number : int
        1 ... 10, as in the standard.
    name : str
        Short identifier, e.g. ``"pitch"`` or ``"pitch_to_surge"``.
    label : str
        Human-readable ``"input -> output"``.
    excitation : str
        Run it is read from, one of :data:`EXCITATIONS`.
    input_quantity : {"rate", "angle", "specific_force"}
        Aircraft quantity in the denominator (rate or angle of the rotated axis, or the specific
        force of the translated axis).
    output_quantity : {"rate", "angle", "specific_force"}
        Simulator quantity in the numerator, measured at the head.
    output_axis : int
        Body axis 0, 1, 2 (x, y, z) of the output.
    gain_unit : str
        Unit of the gain.
    """

    number: int
    name: str
    label: str
    excitation: str
    input_quantity: InputQuantity
    output_quantity: OutputQuantity
    output_axis: int
    gain_unit: str


TESTS: tuple[OmctTest, ...] = (
    OmctTest(1, "pitch", "pitch rate -> pitch rate", "pitch", "rate", "rate", 1, "-"),
    OmctTest(2, "roll", "roll rate -> roll rate", "roll", "rate", "rate", 0, "-"),
    OmctTest(3, "yaw", "yaw rate -> yaw rate", "yaw", "rate", "rate", 2, "-"),
    OmctTest(4, "surge", "surge f -> surge f", "surge", "specific_force", "specific_force", 0, "-"),
    OmctTest(5, "sway", "sway f -> sway f", "sway", "specific_force", "specific_force", 1, "-"),
    OmctTest(6, "heave", "heave f -> heave f", "heave", "specific_force", "specific_force", 2, "-"),
    OmctTest(
        7, "pitch_to_surge", "pitch -> surge f", "pitch", "angle", "specific_force", 0, "m/s^2/rad"
    ),
    OmctTest(
        8, "roll_to_sway", "roll -> sway f", "roll", "angle", "specific_force", 1, "m/s^2/rad"
    ),
    OmctTest(
        9,
        "surge_to_pitch",
        "surge f -> pitch",
        "surge",
        "specific_force",
        "angle",
        1,
        "rad/(m/s^2)",
    ),
    OmctTest(
        10, "sway_to_roll", "sway f -> roll", "sway", "specific_force", "angle", 0, "rad/(m/s^2)"
    ),
)
"""The ten OMCT tests, in the standard's order."""


def _positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")


@dataclass(frozen=True)
class OmctAmplitudes:
    """Input amplitude schedule (own choice, see the module docstring).

    Attributes
    ----------
    rot_angle_max_rad : float
        Largest rotation amplitude (rad), > 0.
    rot_rate_max_rad_s : float
        Largest aircraft rate amplitude (rad/s), > 0.
    rot_acc_max_rad_s2 : float
        Largest aircraft angular-acceleration amplitude (rad/s^2), > 0.
    force_mps2 : tuple of 3 float
        Largest specific-force amplitude of the surge, sway, heave runs (m/s^2), each > 0.
    tilt_rate_cap_rad_s : float
        Surge and sway amplitudes are capped at ``g * tilt_rate_cap_rad_s / w`` (rad/s), > 0.
    """

    rot_angle_max_rad: float = math.radians(5.0)
    rot_rate_max_rad_s: float = math.radians(10.0)
    rot_acc_max_rad_s2: float = math.radians(40.0)
    force_mps2: tuple[float, float, float] = (0.5, 0.5, 0.5)
    tilt_rate_cap_rad_s: float = math.radians(2.5)

    def __post_init__(self) -> None:
        _positive("OmctAmplitudes.tilt_rate_cap_rad_s", self.tilt_rate_cap_rad_s)
        _positive("OmctAmplitudes.rot_angle_max_rad", self.rot_angle_max_rad)
        _positive("OmctAmplitudes.rot_rate_max_rad_s", self.rot_rate_max_rad_s)
        _positive("OmctAmplitudes.rot_acc_max_rad_s2", self.rot_acc_max_rad_s2)
        if len(self.force_mps2) != 3:
            raise ValueError("OmctAmplitudes.force_mps2 must have 3 entries (surge, sway, heave)")
        for k, a in enumerate(self.force_mps2):
            _positive(f"OmctAmplitudes.force_mps2[{k}]", float(a))
        if self.rot_angle_max_rad > math.radians(20.0):
            raise ValueError("OmctAmplitudes.rot_angle_max_rad must be <= 20 deg (platform limits)")

    def amplitude(self, excitation: str, omega_rad_s: float) -> float:
        """Input amplitude of run ``excitation`` at ``omega_rad_s``.

        Returns
        -------
        float
            Rotation angle amplitude (rad) for pitch/roll/yaw, specific-force amplitude (m/s^2)
            for surge/sway/heave.
        """
        if excitation in _ROT_AXIS:
            w = float(omega_rad_s)
            return min(
                self.rot_angle_max_rad, self.rot_rate_max_rad_s / w, self.rot_acc_max_rad_s2 / w**2
            )
        if excitation in _TRANS_AXIS:
            a = float(self.force_mps2[_TRANS_AXIS[excitation]])
            if excitation == "heave":
                return a
            return min(a, GRAVITY_MPS2 * self.tilt_rate_cap_rad_s / float(omega_rad_s))
        raise ValueError(f"unknown excitation {excitation!r}; allowed: {', '.join(EXCITATIONS)}")


@dataclass(frozen=True)
class OmctConfig:
    """How the OMCT is run.

    Attributes
    ----------
    frequencies_rad_s : tuple of float
        Test frequencies (rad/s), each > 0; default :data:`OMCT_FREQUENCIES_RAD_S`.
    excitations : tuple of str
        Runs to perform (subset of :data:`EXCITATIONS`); tests whose run is missing are skipped.
    dt_s : float
        Cue sample period (s), in (0, 0.1]; the washout rate (100 Hz).
    settle_periods : float
        Settling time in periods of the test frequency, >= 0.
    settle_min_s : float
        Lower bound of the settling time (s), >= 0.
    measure_periods : int
        Least number of whole periods in the fit window, >= 1.
    measure_min_s : float
        Least length of the fit window (s), >= 0; more whole periods are added to reach it.
    rotation_specific_force : {"constant", "gravity"}
        Aircraft specific force during the rotational runs: held at trim (OMCT) or that of a
        rotation in gravity.
    amplitudes : OmctAmplitudes
        Input amplitude schedule.
    workers : int
        Worker processes, >= 1, of the local cluster :func:`run_omct` starts when it is given no
        engine (1: run in this process); recorded in the result. Does not change the numbers.
    """

    frequencies_rad_s: tuple[float, ...] = OMCT_FREQUENCIES_RAD_S
    excitations: tuple[str, ...] = EXCITATIONS
    dt_s: float = 0.01
    settle_periods: float = 1.0
    settle_min_s: float = 15.0
    measure_periods: int = 2
    measure_min_s: float = 10.0
    rotation_specific_force: Literal["constant", "gravity"] = "constant"
    amplitudes: OmctAmplitudes = field(default_factory=OmctAmplitudes)
    workers: int = 2

    def __post_init__(self) -> None:
        if not self.frequencies_rad_s:
            raise ValueError("OmctConfig.frequencies_rad_s must not be empty")
        for w in self.frequencies_rad_s:
            _positive("OmctConfig.frequencies_rad_s[...]", float(w))
        bad = [e for e in self.excitations if e not in EXCITATIONS]
        if bad or not self.excitations:
            raise ValueError(
                f"OmctConfig.excitations must be a non-empty subset of {EXCITATIONS}, got {bad}"
            )
        if not (0.0 < self.dt_s <= 0.1):
            raise ValueError(f"OmctConfig.dt_s must be in (0, 0.1] s, got {self.dt_s!r}")
        if not (self.settle_periods >= 0.0 and self.settle_min_s >= 0.0):
            raise ValueError("OmctConfig.settle_periods and settle_min_s must be >= 0")
        if int(self.measure_periods) != self.measure_periods or self.measure_periods < 1:
            raise ValueError(
                f"OmctConfig.measure_periods must be an integer >= 1, got {self.measure_periods!r}"
            )
        if not self.measure_min_s >= 0.0:
            raise ValueError("OmctConfig.measure_min_s must be >= 0")
        if self.rotation_specific_force not in ("constant", "gravity"):
            raise ValueError(
                "OmctConfig.rotation_specific_force must be 'constant' or 'gravity', "
                f"got {self.rotation_specific_force!r}"
            )
        if int(self.workers) != self.workers or self.workers < 1:
            raise ValueError(f"OmctConfig.workers must be an integer >= 1, got {self.workers!r}")
        object.__setattr__(
            self, "frequencies_rad_s", tuple(float(w) for w in self.frequencies_rad_s)
        )
        object.__setattr__(self, "excitations", tuple(self.excitations))

    def timing(self, omega_rad_s: float) -> tuple[float, int, float]:
        """``(settle_s, n_periods, duration_s)`` of the run at ``omega_rad_s``."""
        period = 2.0 * math.pi / omega_rad_s
        settle = max(self.settle_periods * period, self.settle_min_s)
        n = max(int(self.measure_periods), math.ceil(self.measure_min_s / period - 1e-9))
        return settle, n, settle + n * period


# --- excitation signals --------------------------------------------------------------------


@dataclass(frozen=True)
class Excitation:
    """One sinusoidal excitation run.

    Attributes
    ----------
    name : str
        One of :data:`EXCITATIONS`.
    omega_rad_s : float
        Frequency (rad/s).
    amplitude : float
        Rotation angle (rad) or specific force (m/s^2) amplitude.
    settle_s : float
        Settling time before the fit window (s); the fade-in lasts ``settle_s / 2``.
    n_periods : int
        Whole periods in the fit window.
    duration_s : float
        Run length (s).
    """

    name: str
    omega_rad_s: float
    amplitude: float
    settle_s: float
    n_periods: int
    duration_s: float

    @property
    def is_rotation(self) -> bool:
        """True for the pitch, roll and yaw runs."""
        return self.name in _ROT_AXIS

    @property
    def axis(self) -> int:
        """Body axis (0, 1, 2) of the excitation."""
        return _ROT_AXIS[self.name] if self.is_rotation else _TRANS_AXIS[self.name]

    @property
    def fit_window_s(self) -> tuple[float, float]:
        """``(t_start, t_end)`` of the fit window: the last ``n_periods`` whole periods."""
        return self.duration_s - self.n_periods * 2.0 * math.pi / self.omega_rad_s, self.duration_s


def make_excitation(name: str, omega_rad_s: float, config: OmctConfig) -> Excitation:
    """The excitation run ``name`` at ``omega_rad_s`` with ``config``'s timing and amplitudes."""
    settle, n, duration = config.timing(omega_rad_s)
    amp = config.amplitudes.amplitude(name, omega_rad_s)
    return Excitation(name, float(omega_rad_s), amp, settle, n, duration)


def _fade(t: F64, t_ramp: float) -> tuple[F64, F64]:
    """Raised-cosine fade-in ``w(t)`` (0 -> 1 over ``t_ramp``) and its derivative."""
    if t_ramp <= 0.0:
        return np.ones_like(t), np.zeros_like(t)
    x = np.clip(t / t_ramp, 0.0, 1.0)
    w = 0.5 - 0.5 * np.cos(np.pi * x)
    dw = np.where((t > 0.0) & (t < t_ramp), 0.5 * np.pi / t_ramp * np.sin(np.pi * x), 0.0)
    return w, dw


def excitation_cues(
    exc: Excitation,
    dt_s: float = 0.01,
    rotation_specific_force: Literal["constant", "gravity"] = "constant",
) -> AircraftCues:
    """Aircraft cues of an excitation run at the pilot reference point (module docstring).

    Parameters
    ----------
    exc : Excitation
    dt_s : float
        Sample period (s).
    rotation_specific_force : {"constant", "gravity"}
        Specific force during rotational runs.

    Returns
    -------
    AircraftCues
        Uniformly sampled from 0 to the first sample at or after ``exc.duration_s``, with
        ``euler_rad`` set.
    """
    n = int(math.ceil(exc.duration_s / dt_s - 1e-9)) + 1  # covers the whole fit window
    t = np.arange(n) * dt_s
    w, dw = _fade(t, 0.5 * exc.settle_s)
    s, c = np.sin(exc.omega_rad_s * t), np.cos(exc.omega_rad_s * t)
    a = exc.amplitude
    f = np.zeros((n, 3))
    f[:, 2] = -GRAVITY_MPS2
    omega = np.zeros((n, 3))
    euler = np.zeros((n, 3))
    k = exc.axis
    if exc.is_rotation:
        euler[:, k] = w * a * s
        omega[:, k] = dw * a * s + w * a * exc.omega_rad_s * c
        if rotation_specific_force == "gravity":
            f = gravity_specific_force_body(euler)
    else:
        f[:, k] += w * a * s
    return AircraftCues(
        name=f"omct-{exc.name}-{exc.omega_rad_s:g}",
        t_s=t,
        f_mps2=f,
        omega_rad_s=omega,
        euler_rad=euler,
    )


# --- the chain and the sine fit ------------------------------------------------------------


@dataclass(frozen=True)
class ChainOutput:
    """What a chain measured at the pilot head (aircraft convention).

    Attributes
    ----------
    t_s : ndarray (M,)
        Sample times (s), same origin as the cues.
    f_mps2 : ndarray (M, 3)
        Head specific force (m/s^2); ``(0, 0, -g)`` at rest.
    omega_rad_s : ndarray (M, 3)
        Head angular rate, body axes (rad/s).
    info : dict
        Optional scalar diagnostics of the run (e.g. safety-layer activity, max excursion).
    """

    t_s: F64
    f_mps2: F64
    omega_rad_s: F64
    info: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        m = np.asarray(self.t_s).shape[0]
        for name in ("f_mps2", "omega_rad_s"):
            if np.asarray(getattr(self, name)).shape != (m, 3):
                raise ValueError(f"ChainOutput.{name} must have shape ({m}, 3)")


class Chain(Protocol):
    """A cueing chain under test: aircraft cues in, head motion out (picklable for workers)."""

    def __call__(self, cues: AircraftCues) -> ChainOutput: ...


@dataclass(frozen=True)
class SineFit:
    """Least-squares fit ``y = a sin(w t) + b cos(w t) + c``.

    Attributes
    ----------
    phasor : complex
        ``a + j b``: ``y - c = Im(phasor * exp(j w t))``; ``|phasor|`` is the amplitude.
    offset : float
        ``c``.
    residual_rms : float
        RMS of the fit residual (units of ``y``).
    """

    phasor: complex
    offset: float
    residual_rms: float


def fit_sine(t_s: ArrayLike, y: ArrayLike, omega_rad_s: float) -> SineFit:
    """Fit sine + cosine + offset at ``omega_rad_s`` to ``y(t)`` by least squares.

    Parameters
    ----------
    t_s : array_like (M,)
        Sample times (s), M >= 3.
    y : array_like (M,)
        Samples.
    omega_rad_s : float
        Known frequency (rad/s).

    Returns
    -------
    SineFit
    """
    t = np.asarray(t_s, dtype=float)
    yy = np.asarray(y, dtype=float)
    if t.ndim != 1 or yy.shape != t.shape or t.shape[0] < 3:
        raise ValueError("fit_sine: t_s and y must be 1-D of equal length >= 3")
    a = np.column_stack([np.sin(omega_rad_s * t), np.cos(omega_rad_s * t), np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(a, yy, rcond=None)
    res = yy - a @ coef
    return SineFit(complex(coef[0], coef[1]), float(coef[2]), float(np.sqrt(np.mean(res**2))))


@dataclass(frozen=True)
class RunMeasurement:
    """Fitted complex amplitudes of one excitation run.

    Attributes
    ----------
    excitation : Excitation
    input_phasor : complex
        Aircraft input at the excited axis: rate (rad/s) for rotations, specific-force
        deviation (m/s^2) for translations.
    f_phasor, omega_phasor : tuple of 3 complex
        Head specific force (m/s^2) and rate (rad/s) per body axis.
    f_residual, omega_residual : tuple of 3 float
        Fit residual RMS relative to the fitted amplitude (0 when the amplitude is 0).
    wall_s : float
        Wall time of the chain run (s).
    info : dict
        The chain's diagnostics.
    """

    excitation: Excitation
    input_phasor: complex
    f_phasor: tuple[complex, complex, complex]
    omega_phasor: tuple[complex, complex, complex]
    f_residual: tuple[float, float, float]
    omega_residual: tuple[float, float, float]
    wall_s: float
    info: dict[str, float] = field(default_factory=dict)


def _window(t: F64, exc: Excitation) -> NDArray[np.bool_]:
    t0, t1 = exc.fit_window_s
    eps = 1e-9
    sel = (t >= t0 - eps) & (t <= t1 + eps)
    if int(np.count_nonzero(sel)) < 3:
        raise ValueError(
            f"run {exc.name} at {exc.omega_rad_s} rad/s: fewer than 3 samples in the fit window "
            f"[{t0:.3f}, {t1:.3f}] s (chain output ends at {t[-1]:.3f} s)"
        )
    return sel


def _rel(fit: SineFit) -> float:
    amp = abs(fit.phasor)
    return fit.residual_rms / amp if amp > 0.0 else 0.0


def measure_excitation(chain: Chain, exc: Excitation, config: OmctConfig) -> RunMeasurement:
    """Run ``exc`` through ``chain`` and fit input and outputs over the fit window."""
    cues = excitation_cues(exc, config.dt_s, config.rotation_specific_force)
    t0 = time.perf_counter()
    out = chain(cues)
    wall = time.perf_counter() - t0
    w = exc.omega_rad_s
    sel_in = _window(cues.t_s, exc)
    src = cues.omega_rad_s if exc.is_rotation else cues.f_mps2
    u = fit_sine(cues.t_s[sel_in], src[sel_in, exc.axis], w)
    t_out = np.asarray(out.t_s, dtype=float)
    sel = _window(t_out, exc)
    ff = [fit_sine(t_out[sel], np.asarray(out.f_mps2)[sel, i], w) for i in range(3)]
    fo = [fit_sine(t_out[sel], np.asarray(out.omega_rad_s)[sel, i], w) for i in range(3)]
    return RunMeasurement(
        excitation=exc,
        input_phasor=u.phasor,
        f_phasor=(ff[0].phasor, ff[1].phasor, ff[2].phasor),
        omega_phasor=(fo[0].phasor, fo[1].phasor, fo[2].phasor),
        f_residual=(_rel(ff[0]), _rel(ff[1]), _rel(ff[2])),
        omega_residual=(_rel(fo[0]), _rel(fo[1]), _rel(fo[2])),
        wall_s=wall,
        info=dict(out.info),
    )


def transfer(test: OmctTest, run: RunMeasurement) -> tuple[complex, float]:
    """Complex frequency response of ``test`` from its run, and its output fit residual.

    Angles are rates divided by ``j w`` (see the module docstring).
    """
    jw = 1j * run.excitation.omega_rad_s
    if test.input_quantity == "angle":
        u = run.input_phasor / jw
    else:
        u = run.input_phasor
    k = test.output_axis
    if test.output_quantity == "specific_force":
        y, res = run.f_phasor[k], run.f_residual[k]
    else:
        y, res = run.omega_phasor[k], run.omega_residual[k]
        if test.output_quantity == "angle":
            y = y / jw
    return y / u, res


# --- results -------------------------------------------------------------------------------


@dataclass(frozen=True)
class OmctTestResult:
    """Frequency response of one test.

    Attributes
    ----------
    test : OmctTest
    frequencies_rad_s : ndarray (K,)
    gain : ndarray (K,)
        In ``test.gain_unit``.
    phase_deg : ndarray (K,)
        Simulator output relative to the aircraft input (deg), unwrapped along frequency.
    residual : ndarray (K,)
        Relative fit residual of the output channel.
    """

    test: OmctTest
    frequencies_rad_s: F64
    gain: F64
    phase_deg: F64
    residual: F64


@dataclass(frozen=True)
class OmctResult:
    """A full OMCT of one washout.

    Attributes
    ----------
    washout : str
        Name of the washout (or chain) measured.
    config : OmctConfig
    tests : tuple of OmctTestResult
        In test-number order (only tests whose run was performed).
    runs : tuple of RunMeasurement
    wall_time_s : float
        Wall time of the whole OMCT (s).
    """

    washout: str
    config: OmctConfig
    tests: tuple[OmctTestResult, ...]
    runs: tuple[RunMeasurement, ...]
    wall_time_s: float

    def test(self, number: int) -> OmctTestResult:
        """Result of test ``number`` (1 ... 10)."""
        for r in self.tests:
            if r.test.number == number:
                return r
        raise KeyError(f"test {number} was not run")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready representation (complex numbers as ``[re, im]``)."""
        cfg = self.config
        amps = {
            name: [cfg.amplitudes.amplitude(name, w) for w in cfg.frequencies_rad_s]
            for name in cfg.excitations
        }
        return {
            "format": "stewart-twin-omct/1",
            "washout": self.washout,
            "frequencies_rad_s": list(cfg.frequencies_rad_s),
            "input_amplitudes": {
                "units": {"pitch/roll/yaw": "rad (rotation angle)", "surge/sway/heave": "m/s^2"},
                "source": "own choice (stewart_twin.analysis.omct docstring); "
                "not the standard's table",
                **amps,
            },
            "config": {
                "dt_s": cfg.dt_s,
                "settle_periods": cfg.settle_periods,
                "settle_min_s": cfg.settle_min_s,
                "measure_periods": cfg.measure_periods,
                "measure_min_s": cfg.measure_min_s,
                "rotation_specific_force": cfg.rotation_specific_force,
                "workers": cfg.workers,
            },
            "wall_time_s": self.wall_time_s,
            "tests": [
                {
                    "number": r.test.number,
                    "name": r.test.name,
                    "label": r.test.label,
                    "excitation": r.test.excitation,
                    "gain_unit": r.test.gain_unit,
                    "gain": r.gain.tolist(),
                    "phase_deg": r.phase_deg.tolist(),
                    "fit_residual": r.residual.tolist(),
                }
                for r in self.tests
            ],
            "runs": [
                {
                    "excitation": m.excitation.name,
                    "omega_rad_s": m.excitation.omega_rad_s,
                    "amplitude": m.excitation.amplitude,
                    "settle_s": m.excitation.settle_s,
                    "n_periods": m.excitation.n_periods,
                    "duration_s": m.excitation.duration_s,
                    "wall_s": m.wall_s,
                    "input_phasor": [m.input_phasor.real, m.input_phasor.imag],
                    "f_phasor": [[z.real, z.imag] for z in m.f_phasor],
                    "omega_phasor": [[z.real, z.imag] for z in m.omega_phasor],
                    "f_residual": list(m.f_residual),
                    "omega_residual": list(m.omega_residual),
                    "info": m.info,
                }
                for m in self.runs
            ],
        }


def assemble(
    washout: str, config: OmctConfig, runs: Sequence[RunMeasurement], wall_time_s: float
) -> OmctResult:
    """Build the per-test frequency responses from the run measurements."""
    by_key = {(m.excitation.name, m.excitation.omega_rad_s): m for m in runs}
    results = []
    for test in TESTS:
        if test.excitation not in config.excitations:
            continue
        hs, res = [], []
        for w in config.frequencies_rad_s:
            h, r = transfer(test, by_key[(test.excitation, w)])
            hs.append(h)
            res.append(r)
        h_arr = np.asarray(hs, dtype=complex)
        phase = np.degrees(np.unwrap(np.angle(h_arr)))
        results.append(
            OmctTestResult(
                test,
                np.asarray(config.frequencies_rad_s, dtype=float),
                np.abs(h_arr),
                phase,
                np.asarray(res, dtype=float),
            )
        )
    order = {(n, w): i for i, (n, w) in enumerate(by_key)}
    ordered = sorted(
        runs,
        key=lambda m: (
            EXCITATIONS.index(m.excitation.name),
            m.excitation.omega_rad_s,
            order[(m.excitation.name, m.excitation.omega_rad_s)],
        ),
    )
    return OmctResult(washout, config, tuple(results), tuple(ordered), float(wall_time_s))


def _measure_task(job: tuple[Chain, Excitation, OmctConfig]) -> RunMeasurement:
    """One excitation run (an engine task)."""
    return measure_excitation(*job)


def run_omct(
    chain: Chain,
    washout: str,
    config: OmctConfig | None = None,
    progress: Callable[[str], None] | None = None,
    engine: Engine | None = None,
) -> OmctResult:
    """Run the OMCT of ``chain``: all excitation runs, fits, and the ten tests.

    Parameters
    ----------
    chain : Chain
        ``AircraftCues -> ChainOutput``; must be picklable (a module-level class) unless the
        runs are made in this process.
    washout : str
        Name recorded in the result.
    config : OmctConfig, optional
    progress : callable, optional
        Called with one line of text after each run.
    engine : Engine, optional
        Started engine to run the excitations on; default a local cluster of
        ``config.workers`` processes (``workers=1``: in this process). The result does not
        depend on it.

    Returns
    -------
    OmctResult
    """
    cfg = config or OmctConfig()
    excs = [make_excitation(n, w, cfg) for n in cfg.excitations for w in cfg.frequencies_rad_s]
    excs.sort(key=lambda e: -e.duration_s)  # longest first: better load balance
    t0 = time.perf_counter()
    runs: list[RunMeasurement] = []
    total = len(excs)

    def report(m: RunMeasurement) -> None:
        runs.append(m)
        if progress is not None:
            e = m.excitation
            progress(
                f"[{len(runs):3d}/{total}] {e.name:5s} w={e.omega_rad_s:6.3f} rad/s "
                f"({e.duration_s:6.1f} s simulated in {m.wall_s:6.1f} s wall, "
                f"{time.perf_counter() - t0:7.1f} s elapsed)"
            )

    def run_all(eng: Engine) -> None:
        for done in eng.map_unordered(_measure_task, [(chain, e, cfg) for e in excs]):
            if done.error is not None:
                raise done.error
            report(done.result)

    if engine is not None:
        run_all(engine)
    else:
        with Engine(workers=0 if cfg.workers == 1 else cfg.workers) as own:
            run_all(own)
    return assemble(washout, cfg, runs, time.perf_counter() - t0)


# --- the real chain ------------------------------------------------------------------------


@dataclass(frozen=True)
class PipelineChain:
    """The closed loop of :mod:`stewart_twin.loop` with a named washout (picklable).

    Attributes
    ----------
    washout : str
        Washout name understood by the pipeline (``classical``, ``classical-tuned``, ``mpc``).
    use_safety : bool
        Route the commands through the safety layer (the real chain); ``False`` for diagnosis.
    """

    washout: str
    use_safety: bool = True

    def __call__(self, cues: AircraftCues) -> ChainOutput:
        from stewart_twin import loop  # deferred: MuJoCo is loaded in the worker

        return _pipeline_output(loop, self.washout, cues, self.use_safety)


def _pipeline_output(
    pipeline: Any, washout: str, cues: AircraftCues, use_safety: bool = True
) -> ChainOutput:
    cfg = pipeline.LoopConfig(use_safety=use_safety)
    run = pipeline.run_closed_loop(cues, washout, config=cfg)
    m = run.metrics
    # interventions while the excitation runs; the end-of-run park (which starts from a moving
    # platform and may decelerate it at the Table 4 limits) is not part of the measurement
    t_end = float(cues.t_s[-1])
    during = [k for t, k in run.safety_events if t <= t_end + 1e-9 and k != "park"]
    info = {
        "safety_interventions": float(len(during)),
        "leg_violations_cmd": float(m["legs"]["violations_cmd"]),
        "leg_violations_measured": float(m["legs"]["violations_measured"]),
        "leg_margin_m": float(m["legs"]["margin_m"]),
        "workspace_max_fraction": float(max(m["workspace"].values())),
        "realtime_factor": float(m["realtime_factor"] or 0.0),
    }
    return ChainOutput(
        t_s=np.asarray(run.t_s, dtype=float),
        f_mps2=np.asarray(run.sim[:, :3], dtype=float),
        omega_rad_s=np.asarray(run.sim[:, 3:], dtype=float),
        info=info,
    )


WASHOUT_CHOICES: tuple[str, ...] = ("classical", "classical-tuned", "mpc")
