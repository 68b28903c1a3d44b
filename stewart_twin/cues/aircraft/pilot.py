"""Scripted upset entry and the FAA / AUPRTA recovery pilot, as a logged state machine.

The pilot flies through inner loops a human pilot would close by feel: a load-factor loop on the
elevator (with pitch-rate damping and an angle-of-attack limiter), a roll-rate loop on the
ailerons and a speed loop on the throttle. Every control is rate limited, because the JSBSim
transports have no actuator dynamics and a control step would be an unphysical spike at the
pilot station.

Phases (the label logged with every sample):

``trim``
    straight and level lead-in on the trimmed controls (fly-in entry only);
``entry``
    the scripted manoeuvre that creates the upset, until the FAA criterion is met;
``recognition``
    the recognition delay: controls held as they were at the upset point;
``disconnect``
    autopilot / autothrottle off, the entry input released (controls back toward trim);
``unload``
    nose high, or near the stall: push to ``unload_g``; banked nose high, the bank is kept
    (at most ``max_bank_nose_high_deg``) so the lift vector helps the nose down;
``roll_level``
    roll wings level in the shortest direction; nose low without pulling, nose high while
    still unloaded;
``pull_up``
    nose low: pull to recover the flight path within ``max_pull_g``, thrust idle, speed brake
    if fast;
``level_off``
    capture level flight, thrust back to the target speed;
``settled``
    wings level and flight path within the recovered tolerance.

Sequences: nose low ``disconnect -> [unload] -> [roll_level] -> pull_up -> level_off ->
settled``; nose high ``disconnect -> unload -> [roll_level] -> level_off -> settled``.

Besides the FAA upsets, two flights (:data:`FLIGHT_KINDS`): ``level`` holds wings-level flight
after the lead-in (``trim -> level_off -> settled``, for flights in turbulence), and ``wake``
does the same until the wake-vortex encounter at ``wake_onset_s``, where the controls are held
for the recognition delay (``recognition``) and the nose-low sequence follows (the pilot rolls
wings level, then recovers the flight path).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from stewart_twin.core.frames import GRAVITY_MPS2
from stewart_twin.cues.aircraft.jsbsim_source import Controls, FlightState, TrimResult

UPSET_KINDS: tuple[str, ...] = ("nose_low", "nose_high", "bank_nose_low", "bank_nose_high")
"""The four FAA upset scenarios (AC 120-111 / AUPRTA)."""
FLIGHT_KINDS: tuple[str, ...] = (*UPSET_KINDS, "level", "wake")
"""Everything the pilot flies: the FAA upsets, level flight, and a wake-vortex encounter."""
ENTRY_MODES: tuple[str, ...] = ("fly-in", "direct")
"""``fly-in``: scripted manoeuvre from trimmed flight; ``direct``: start in the upset attitude."""

FAA_NOSE_UP_DEG: float = 25.0
"""Upset: pitch attitude above this, nose up (deg)."""
FAA_NOSE_DOWN_DEG: float = -10.0
"""Upset: pitch attitude below this, nose down (deg)."""
FAA_BANK_DEG: float = 45.0
"""Upset: bank angle above this (deg)."""

RECOVERED_BANK_DEG: float = 5.0
"""Recovered: wings level within this bank (deg)."""
RECOVERED_GAMMA_DEG: float = 3.0
"""Recovered: flight path within this of level (deg)."""

PHASES: tuple[str, ...] = (
    "trim",
    "entry",
    "recognition",
    "disconnect",
    "unload",
    "roll_level",
    "pull_up",
    "level_off",
    "settled",
)
"""Every phase label, in flight order."""

_D2R = math.pi / 180.0


def faa_upset_met(kind: str, phi_rad: float, theta_rad: float) -> bool:
    """Whether the attitude meets the FAA upset definition for scenario ``kind``.

    ``nose_low``: pitch below -10 deg; ``nose_high``: pitch above +25 deg; the bank scenarios
    need in addition (``bank_*``) a bank beyond 45 deg.
    """
    theta_deg, bank_deg = theta_rad / _D2R, abs(phi_rad) / _D2R
    nose_low = theta_deg < FAA_NOSE_DOWN_DEG
    nose_high = theta_deg > FAA_NOSE_UP_DEG
    banked = bank_deg > FAA_BANK_DEG
    if kind == "nose_low":
        return nose_low
    if kind == "nose_high":
        return nose_high
    if kind == "bank_nose_low":
        return banked and nose_low
    if kind == "bank_nose_high":
        return banked and nose_high
    raise ValueError(f"upset kind must be one of {UPSET_KINDS}, got {kind!r}")


def is_recovered(phi_rad: float, gamma_rad: float) -> bool:
    """Wings level within 5 deg and flight path within 3 deg of level."""
    return abs(phi_rad) < RECOVERED_BANK_DEG * _D2R and abs(gamma_rad) < RECOVERED_GAMMA_DEG * _D2R


@dataclass(frozen=True)
class PilotConfig:
    """What the scripted pilot does, in one scenario.

    Attributes
    ----------
    upset : str
        One of :data:`FLIGHT_KINDS`.
    entry_mode : str
        One of :data:`ENTRY_MODES`; ``direct`` only for an FAA upset.
    target_speed_kcas : float
        Speed to return to after the recovery (kt).
    lead_in_s : float
        Trimmed level flight before a fly-in entry (s), >= 0.
    entry_nz_g : float
        Load factor held during the pitch part of a fly-in entry (g): < 1 to push the nose
        down, > 1 to pull it up.
    entry_bank_deg : float
        Bank the entry rolls to (deg, sign = direction); 0 for the wings-level scenarios.
    entry_pitch_deg : float
        Bank nose high: the pitch at which the roll-in starts (deg).
    entry_roll_nz_g : float
        Load factor held while rolling in (g).
    entry_roll_rate_deg_s : float
        Largest roll rate of the entry (deg/s).
    entry_timeout_s : float
        Fail if the entry has not met the FAA criterion after this long (s).
    recognition_delay_s : float
        Time between meeting the criterion and the first recovery input (s).
    max_pull_g : float
        Largest load factor of the recovery pull (g).
    unload_g : float
        Load factor of the nose-high unload (g).
    max_bank_nose_high_deg : float
        Nose high and banked: bank kept, but limited to this (deg).
    recovery_roll_rate_deg_s : float
        Largest roll rate of the recovery (deg/s).
    alpha_max_deg : float
        Angle-of-attack limiter of the elevator loop (deg), below the stall.
    wake_onset_s : float
        ``wake``: start of the encounter, where the recognition delay starts (s).
    """

    upset: str
    entry_mode: str = "fly-in"
    target_speed_kcas: float = 250.0
    lead_in_s: float = 2.0
    entry_nz_g: float = 1.0
    entry_bank_deg: float = 0.0
    entry_pitch_deg: float = 26.0
    entry_roll_nz_g: float = 1.0
    entry_roll_rate_deg_s: float = 10.0
    entry_timeout_s: float = 30.0
    recognition_delay_s: float = 1.5
    max_pull_g: float = 2.0
    unload_g: float = 0.5
    max_bank_nose_high_deg: float = 60.0
    recovery_roll_rate_deg_s: float = 15.0
    alpha_max_deg: float = 11.0
    wake_onset_s: float = 0.0

    def __post_init__(self) -> None:
        if self.upset not in FLIGHT_KINDS:
            raise ValueError(f"upset must be one of {FLIGHT_KINDS}, got {self.upset!r}")
        if self.entry_mode not in ENTRY_MODES:
            raise ValueError(f"entry_mode must be one of {ENTRY_MODES}, got {self.entry_mode!r}")
        if self.entry_mode == "direct" and self.upset not in UPSET_KINDS:
            raise ValueError(f"entry_mode 'direct' needs an FAA upset, got {self.upset!r}")
        checks = {
            "target_speed_kcas": (100.0, 400.0),
            "lead_in_s": (0.0, 60.0),
            "entry_nz_g": (-0.5, 2.5),
            "entry_bank_deg": (-90.0, 90.0),
            "entry_pitch_deg": (0.0, 60.0),
            "entry_roll_nz_g": (0.0, 2.5),
            "entry_roll_rate_deg_s": (1.0, 40.0),
            "entry_timeout_s": (1.0, 120.0),
            "recognition_delay_s": (0.0, 10.0),
            "max_pull_g": (1.2, 2.5),
            "unload_g": (0.0, 1.0),
            "max_bank_nose_high_deg": (0.0, 90.0),
            "recovery_roll_rate_deg_s": (1.0, 40.0),
            "alpha_max_deg": (2.0, 20.0),
            "wake_onset_s": (0.0, 600.0),
        }
        for name, (lo, hi) in checks.items():
            v = getattr(self, name)
            if not (isinstance(v, int | float) and lo <= v <= hi):
                raise ValueError(f"{name} must be in [{lo:g}, {hi:g}], got {v!r}")
        if self.upset.startswith("bank") and abs(self.entry_bank_deg) <= FAA_BANK_DEG:
            raise ValueError(
                f"entry_bank_deg must exceed {FAA_BANK_DEG:g} deg in magnitude for a bank "
                f"scenario, got {self.entry_bank_deg:g}"
            )


# --- control rate limits (normalised units per second) --------------------------------------
ELEVATOR_RATE_PER_S: float = 1.0
AILERON_RATE_PER_S: float = 1.5
THROTTLE_RATE_PER_S: float = 0.5
SPEEDBRAKE_RATE_PER_S: float = 0.25
NZ_ONSET_G_PER_S: float = 1.0
"""Largest rate of change of the commanded load factor (g/s)."""
# load-factor loop gains at the trim dynamic pressure (elevator per g, per g s, per rad/s)
ELEV_KP: float = 0.8
ELEV_KI: float = 0.8
ELEV_KQ: float = 3.0


def _toward(current: float, target: float, max_step: float) -> float:
    return current + min(max_step, max(-max_step, target - current))


def _wrap_pi(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass
class _Loops:
    nz_cmd: float = 1.0
    nz_int: float = 0.0
    p_int: float = 0.0
    v_int: float = 0.0


@dataclass
class RecoveryPilot:
    """The state machine; call :meth:`command` once per integration step.

    Parameters
    ----------
    config : PilotConfig
        Scenario-specific behaviour.
    trim : TrimResult
        The trimmed flight the scenario starts from.
    dt_s : float
        Step (s).
    """

    config: PilotConfig
    trim: TrimResult
    dt_s: float
    phase: str = field(init=False)
    upset_time_s: float | None = field(init=False, default=None)
    recovery_start_s: float | None = field(init=False, default=None)
    settled_time_s: float | None = field(init=False, default=None)
    _t_phase: float = field(init=False, default=0.0)
    _ctl: Controls = field(init=False)
    _loops: _Loops = field(init=False, default_factory=_Loops)
    _entry_stage: int = field(init=False, default=0)
    _speedbrake_out: bool = field(init=False, default=False)

    def __post_init__(self) -> None:
        self._ctl = self.trim.controls
        if self.config.entry_mode == "direct":
            self.phase = "recognition"
            self.upset_time_s = 0.0
        elif self.config.lead_in_s > 0.0:
            self.phase = "trim"
        else:
            self.phase = "entry" if self.config.upset in UPSET_KINDS else "level_off"

    # -- public ------------------------------------------------------------------------------

    def command(self, s: FlightState) -> Controls:
        """Update the phase from state ``s`` and return the rate-limited controls."""
        self._advance_phase(s)
        target = self._target_controls(s)
        dt = self.dt_s
        c = self._ctl
        self._ctl = Controls(
            elevator=_toward(c.elevator, target.elevator, ELEVATOR_RATE_PER_S * dt),
            aileron=_toward(c.aileron, target.aileron, AILERON_RATE_PER_S * dt),
            rudder=target.rudder,
            throttle=_toward(c.throttle, target.throttle, THROTTLE_RATE_PER_S * dt),
            speedbrake=_toward(c.speedbrake, target.speedbrake, SPEEDBRAKE_RATE_PER_S * dt),
        )
        self._t_phase += dt
        return self._ctl

    # -- phase logic -------------------------------------------------------------------------

    def _enter(self, phase: str) -> None:
        self.phase = phase
        self._t_phase = 0.0

    def _advance_phase(self, s: FlightState) -> None:
        cfg = self.config
        nose_high = cfg.upset in ("nose_high", "bank_nose_high")
        ph = self.phase
        if (
            cfg.upset == "wake"
            and self.upset_time_s is None
            and s.t_s >= cfg.wake_onset_s - 0.5 * self.dt_s
        ):
            self.upset_time_s = s.t_s
            self.settled_time_s = None
            self._enter("recognition")
            return
        if ph == "trim" and self._t_phase >= cfg.lead_in_s:
            self._enter("entry" if cfg.upset in UPSET_KINDS else "level_off")
            self._loops = _Loops(nz_cmd=s.nz_g)
        elif ph == "entry":
            if faa_upset_met(cfg.upset, s.phi_rad, s.theta_rad):
                self.upset_time_s = s.t_s
                self._enter("recognition")
            elif self._t_phase > cfg.entry_timeout_s:
                from stewart_twin.core.errors import SimulationError

                raise SimulationError(
                    f"{cfg.upset} entry did not meet the FAA criterion within "
                    f"{cfg.entry_timeout_s:g} s (bank {math.degrees(s.phi_rad):.1f} deg, pitch "
                    f"{math.degrees(s.theta_rad):.1f} deg); adjust the entry parameters"
                )
        elif ph == "recognition" and self._t_phase >= cfg.recognition_delay_s:
            self.recovery_start_s = s.t_s
            self._enter("disconnect")
            self._loops = _Loops(nz_cmd=s.nz_g)
        elif ph == "disconnect" and self._t_phase >= 0.3:
            if nose_high or s.alpha_rad > (cfg.alpha_max_deg - 1.0) * _D2R:
                self._enter("unload")
            elif abs(s.phi_rad) > 30.0 * _D2R:
                self._enter("roll_level")
            else:
                self._enter("pull_up")
        elif ph == "unload":
            if nose_high:
                if abs(s.phi_rad) > 10.0 * _D2R and s.theta_rad < 10.0 * _D2R:
                    self._enter("roll_level")
                elif s.gamma_rad < 5.0 * _D2R:
                    self._enter("level_off")
            elif s.alpha_rad < (cfg.alpha_max_deg - 3.0) * _D2R:
                self._enter("roll_level" if abs(s.phi_rad) > 30.0 * _D2R else "pull_up")
        elif ph == "roll_level":
            if nose_high and abs(s.phi_rad) < 20.0 * _D2R:
                self._enter("level_off")
            elif not nose_high and abs(s.phi_rad) < 30.0 * _D2R:
                self._enter("pull_up")
        elif ph == "pull_up" and s.gamma_rad > -5.0 * _D2R:
            self._enter("level_off")
        if self.phase == "level_off" and is_recovered(s.phi_rad, s.gamma_rad):
            self.settled_time_s = s.t_s
            self._enter("settled")

    # -- control laws ------------------------------------------------------------------------

    def _target_controls(self, s: FlightState) -> Controls:
        ph, trim = self.phase, self.trim.controls
        if ph == "trim":
            return trim
        if ph == "recognition":
            return self._ctl  # held
        if ph == "disconnect":
            self._loops.nz_cmd = s.nz_g
            return Controls(
                elevator=trim.elevator,
                aileron=0.0,
                rudder=0.0,
                throttle=self._ctl.throttle,
                speedbrake=self._ctl.speedbrake,
            )
        phi_ref, nz_ref, p_max = self._attitude_targets(s)
        elevator = self._elevator(s, nz_ref)
        aileron = self._aileron(s, phi_ref, p_max)
        throttle, speedbrake = self._thrust_and_drag(s)
        return Controls(elevator, aileron, 0.0, throttle, speedbrake)

    def _attitude_targets(self, s: FlightState) -> tuple[float, float, float]:
        """(bank reference rad, load-factor reference g, roll-rate limit rad/s)."""
        cfg, ph = self.config, self.phase
        p_rec = cfg.recovery_roll_rate_deg_s * _D2R
        if ph == "entry":
            p_entry = cfg.entry_roll_rate_deg_s * _D2R
            if cfg.upset in ("nose_low", "nose_high"):
                return 0.0, cfg.entry_nz_g, p_entry
            if cfg.upset == "bank_nose_low":
                return cfg.entry_bank_deg * _D2R, cfg.entry_roll_nz_g, p_entry
            # bank_nose_high: pull up first, then roll in
            if self._entry_stage == 0 and s.theta_rad > cfg.entry_pitch_deg * _D2R:
                self._entry_stage = 1
            if self._entry_stage == 0:
                return 0.0, cfg.entry_nz_g, p_entry
            return cfg.entry_bank_deg * _D2R, cfg.entry_roll_nz_g, p_entry
        if ph == "unload":
            if cfg.upset == "bank_nose_high":
                bank = min(abs(s.phi_rad), cfg.max_bank_nose_high_deg * _D2R)
                return math.copysign(bank, s.phi_rad), cfg.unload_g, p_rec
            return 0.0 if abs(s.phi_rad) < 30.0 * _D2R else s.phi_rad, cfg.unload_g, p_rec
        if ph == "roll_level":
            if cfg.upset in ("nose_high", "bank_nose_high"):
                return 0.0, max(cfg.unload_g, min(1.0, self._gamma_law(s, 1.0))), p_rec
            return 0.0, 1.0, p_rec
        # pull_up / level_off / settled: flight-path law, full pull allowed once wings near level
        bank_deg = abs(s.phi_rad) / _D2R
        pull_frac = min(1.0, max(0.0, (30.0 - bank_deg) / 20.0))
        n_max = 1.0 + (cfg.max_pull_g - 1.0) * pull_frac
        return 0.0, self._gamma_law(s, n_max), p_rec

    def _gamma_law(self, s: FlightState, n_max: float) -> float:
        """Load factor that brings the flight path to level with a 3 s time constant."""
        v_mps = max(s.airspeed_kts, 80.0) * 0.514444  # calibrated: conservative at altitude
        cos_phi = max(math.cos(s.phi_rad), 0.5)
        n = math.cos(s.gamma_rad) / cos_phi - v_mps * (1.0 / 3.0) * s.gamma_rad / GRAVITY_MPS2
        return min(n_max, max(self.config.unload_g, n))

    def _elevator(self, s: FlightState, nz_ref: float) -> float:
        """Load-factor loop on the elevator, gain scheduled with ~1/qbar.

        PI on the n_z error with pitch-rate damping, and an angle-of-attack limiter that never
        lets the loop pull further into the stall. The commanded load factor moves at most
        :data:`NZ_ONSET_G_PER_S`.
        """
        lp = self._loops
        dt = self.dt_s
        lp.nz_cmd = _toward(lp.nz_cmd, nz_ref, NZ_ONSET_G_PER_S * dt)
        sched = (self.trim.airspeed_kts / max(s.airspeed_kts, 80.0)) ** 2
        sched = min(4.0, max(0.25, sched))
        err = lp.nz_cmd - s.nz_g  # > 0: more g wanted -> nose-up (negative) elevator
        alpha_excess = s.alpha_rad - self.config.alpha_max_deg * _D2R
        if alpha_excess > 0.0:
            err = min(err, -8.0 * alpha_excess)
        lp.nz_int = min(1.0, max(-1.0, lp.nz_int + ELEV_KI * err * dt))
        u = self.trim.controls.elevator + sched * (
            -ELEV_KP * err - lp.nz_int + ELEV_KQ * s.omega_rad_s[1]
        )
        return min(1.0, max(-1.0, u))

    def _aileron(self, s: FlightState, phi_ref: float, p_max: float) -> float:
        """Bank loop: roll-rate command from the bank error, PI on the roll rate."""
        lp = self._loops
        err = _wrap_pi(phi_ref - s.phi_rad)  # shortest direction
        p_cmd = min(p_max, max(-p_max, 0.8 * err))
        sched = min(3.0, max(0.5, self.trim.airspeed_kts / max(s.airspeed_kts, 80.0)))
        e_p = p_cmd - s.omega_rad_s[0]
        lp.p_int = min(0.5, max(-0.5, lp.p_int + 2.0 * e_p * self.dt_s))
        return min(1.0, max(-1.0, sched * (2.0 * e_p + lp.p_int)))

    def _thrust_and_drag(self, s: FlightState) -> tuple[float, float]:
        cfg, ph, lp = self.config, self.phase, self._loops
        v_err = cfg.target_speed_kcas - s.airspeed_kts
        nose_low = cfg.upset in ("nose_low", "bank_nose_low")
        # speed brake: out when well over the target speed in a nose-low recovery
        if nose_low and ph in ("unload", "roll_level", "pull_up") and v_err < -25.0:
            self._speedbrake_out = True
        elif v_err > -5.0:
            self._speedbrake_out = False
        speedbrake = 1.0 if self._speedbrake_out else 0.0
        if ph == "entry":
            return self.trim.controls.throttle, 0.0
        if nose_low and ph in ("unload", "roll_level", "pull_up"):
            return (0.0 if v_err < 0.0 else self._ctl.throttle), speedbrake
        lp.v_int = min(0.6, max(-0.6, lp.v_int + 0.004 * v_err * self.dt_s))
        throttle = self.trim.controls.throttle + 0.03 * v_err + lp.v_int
        return min(1.0, max(0.0, throttle)), speedbrake
