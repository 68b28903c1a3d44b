"""Headless, socket-free JSBSim flight model of a transport and its pilot-station cues.

The aircraft definitions are loaded from :data:`AIRCRAFT_DATA_DIR`, the project's own copy of
JSBSim's bundled 737 and A320 (engines and systems still come from the installed package). The
copy differs from the bundled XML in three ways only (see :func:`make_socket_free_xml`): the
``<input>`` / ``<output>`` socket blocks are removed (the bundled 737 opens a telnet TCP port on
all interfaces and a UDP port), a ``payload`` point mass at the empty-weight CG is added so
that a scenario can set the gross weight, and an ``<external_reactions>`` block adds a body-axis
rolling moment (:data:`WAKE_MOMENT_PROPERTY`, 0 unless a wake encounter sets it).

Pilot-station specific force
----------------------------
JSBSim's ``accelerations/a-pilot-*`` is computed before the forces of the same frame are updated,
so it lags one frame behind. :meth:`FlightModel.state` instead forms a consistent sample from the
current total non-gravitational force and the current angular acceleration::

    f_pilot = F / m + omega_dot x r + omega x (omega x r)

with ``r`` the eyepoint minus the CG in body axes and ``omega`` the inertial body rates. This is
checked against the finite-differenced inertial velocity of the eyepoint in the tests.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import jsbsim
import numpy as np
from numpy.typing import NDArray

from stewart_twin.core.errors import ConvergenceError, SimulationError
from stewart_twin.core.frames import FT_TO_M, GRAVITY_MPS2

F64 = NDArray[np.float64]

KT_MPS: float = 1852.0 / 3600.0
"""Metres per second per knot."""

AIRCRAFT_DATA_DIR: Path = Path(__file__).resolve().parent / "data"
"""The project's socket-free copies of the JSBSim aircraft definitions."""

FLIGHT_RATE_HZ: float = 200.0
"""Integration rate of the flight model (Hz). Fixed, so a flight does not depend on the output
rate; 100, 50, 40 and 200 Hz outputs are exact sub-samples."""


@dataclass(frozen=True)
class AircraftInfo:
    """Static facts of one supported aircraft definition.

    Attributes
    ----------
    name : str
        JSBSim model name (directory and XML file name).
    empty_cg_in : tuple of float
        Empty-weight CG in the structural frame (in); the payload point mass sits here.
    min_weight_lb, max_weight_lb : float
        Allowed gross weight (lb): empty + full fuel as in the XML, up to the certified maximum.
    """

    name: str
    empty_cg_in: tuple[float, float, float]
    min_weight_lb: float
    max_weight_lb: float


AIRCRAFT: dict[str, AircraftInfo] = {
    # 737: 83 000 lb empty + 24 000 lb fuel as defined; 737-300 class MTOW about 139 000 lb.
    "737": AircraftInfo("737", (639.0, 0.0, -40.0), 107_000.0, 139_000.0),
    # A320: 111 000 lb empty + 30 000 lb fuel as defined; MTOW about 172 000 lb.
    "A320": AircraftInfo("A320", (672.0, 0.0, -40.0), 141_000.0, 172_000.0),
}
"""Supported aircraft, by scenario name."""


# --- the socket-free copy -------------------------------------------------------------------


WAKE_MOMENT_PROPERTY: str = "external_reactions/wake_roll/magnitude-lbsft"
"""Rolling moment about the body x axis added by the aircraft copy (ft lbf; > 0 rolls right)."""

_WAKE_REACTIONS_XML = """    <external_reactions>
        <moment name="wake_roll" frame="BODY">
            <direction> <x> 1 </x> <y> 0 </y> <z> 0 </z> </direction>
        </moment>
    </external_reactions>
</fdm_config>"""


def make_socket_free_xml(xml_text: str, payload_location_in: tuple[float, float, float]) -> str:
    """JSBSim aircraft XML without socket I/O, with a ``payload`` point mass and a wake moment.

    Removes every top-level ``<input ... port=...>`` and ``<output ... type/port=...>`` block
    (also a commented-out output block), adds, as the last child of ``<mass_balance>``, a
    point mass named ``payload`` of 0 lb at ``payload_location_in`` (structural frame, in), and,
    as the last child of ``<fdm_config>``, an ``<external_reactions>`` block with one body-axis
    rolling moment ``wake_roll`` (:data:`WAKE_MOMENT_PROPERTY`; magnitude 0 until set).

    Parameters
    ----------
    xml_text : str
        The bundled aircraft XML.
    payload_location_in : tuple of float
        Structural-frame location of the payload point mass (in).

    Returns
    -------
    str
        The modified XML.
    """
    text = re.sub(r"<!--\s*output\b.*?output\s*-->", "", xml_text, flags=re.S)
    text = re.sub(r"<input\s[^>]*\bport\s*=[^>]*/>", "", text)
    text = re.sub(r"<input\s[^>]*\bport\s*=[^>]*>.*?</input>", "", text, flags=re.S)
    text = re.sub(r"<output\s[^>]*/>", "", text)
    text = re.sub(r"<output\s[^>]*\b(?:port|type)\s*=[^>]*>.*?</output>", "", text, flags=re.S)
    x, y, z = payload_location_in
    payload = (
        '    <pointmass name="payload">\n'
        '            <weight unit="LBS"> 0 </weight>\n'
        f'            <location unit="IN"> <x> {x:g} </x> <y> {y:g} </y> <z> {z:g} </z>'
        " </location>\n"
        "        </pointmass>\n"
        "    </mass_balance>"
    )
    if text.count("</mass_balance>") != 1:
        raise ValueError("aircraft XML must have exactly one <mass_balance> block")
    if text.count("</fdm_config>") != 1 or "<external_reactions" in text:
        raise ValueError("aircraft XML must have one <fdm_config> and no <external_reactions>")
    text = text.replace("</mass_balance>", payload, 1)
    return text.replace("</fdm_config>", _WAKE_REACTIONS_XML, 1)


def regenerate_aircraft_data(dest: Path = AIRCRAFT_DATA_DIR) -> list[Path]:
    """Rewrite the socket-free copies from the installed JSBSim package (maintenance helper).

    Returns the written files.
    """
    root = Path(jsbsim.get_default_root_dir())
    written = []
    for info in AIRCRAFT.values():
        src = root / "aircraft" / info.name / f"{info.name}.xml"
        out = dest / info.name / f"{info.name}.xml"
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(make_socket_free_xml(src.read_text(), info.empty_cg_in))
        written.append(out)
    return written


# --- data types -----------------------------------------------------------------------------


@dataclass(frozen=True)
class Controls:
    """Cockpit control positions (normalised, JSBSim convention).

    Attributes
    ----------
    elevator : float
        ``fcs/elevator-cmd-norm`` in [-1, 1]; positive is trailing edge down (nose down).
    aileron : float
        ``fcs/aileron-cmd-norm`` in [-1, 1]; positive rolls right.
    rudder : float
        ``fcs/rudder-cmd-norm`` in [-1, 1].
    throttle : float
        ``fcs/throttle-cmd-norm`` of every engine, in [0, 1].
    speedbrake : float
        ``fcs/speedbrake-cmd-norm`` in [0, 1].
    """

    elevator: float = 0.0
    aileron: float = 0.0
    rudder: float = 0.0
    throttle: float = 0.0
    speedbrake: float = 0.0


@dataclass(frozen=True)
class FlightState:
    """One consistent sample of the flight (SI and aircraft convention unless named otherwise).

    Attributes
    ----------
    t_s : float
        Simulation time (s).
    f_pilot_mps2 : ndarray (3,)
        Specific force at the pilot station, body axes x fwd, y right, z down (m/s^2).
    f_cg_mps2 : ndarray (3,)
        Specific force at the CG, ``F / m`` (m/s^2).
    omega_rad_s : ndarray (3,)
        Body rates p, q, r relative to the Earth (rad/s).
    euler_rad : ndarray (3,)
        phi, theta, psi (rad); psi in [0, 2 pi).
    alpha_rad, beta_rad, gamma_rad : float
        Angle of attack, sideslip and flight-path angle (rad).
    airspeed_kts : float
        Calibrated airspeed (kt).
    true_airspeed_mps : float
        True airspeed (m/s).
    altitude_m, altitude_agl_m : float
        Altitude above sea level and above ground (m).
    nz_g : float
        Normal load factor at the CG, ``-f_cg_z / g`` (1 in level flight).
    """

    t_s: float
    f_pilot_mps2: F64
    f_cg_mps2: F64
    omega_rad_s: F64
    euler_rad: F64
    alpha_rad: float
    beta_rad: float
    gamma_rad: float
    airspeed_kts: float
    true_airspeed_mps: float
    altitude_m: float
    altitude_agl_m: float
    nz_g: float

    @property
    def phi_rad(self) -> float:
        """Bank angle in (-pi, pi] (rad)."""
        return float(self.euler_rad[0])

    @property
    def theta_rad(self) -> float:
        """Pitch attitude (rad)."""
        return float(self.euler_rad[1])


@dataclass(frozen=True)
class TrimResult:
    """The trimmed straight-and-level flight that every scenario starts from.

    Attributes
    ----------
    controls : Controls
        Control positions at trim (elevator command 0, pitch trim holds the moment).
    pitch_trim : float
        ``fcs/pitch-trim-cmd-norm`` set by the trim.
    alpha_rad, theta_rad : float
        Trimmed angle of attack and pitch attitude (rad).
    airspeed_kts : float
        Calibrated airspeed (kt).
    weight_lb : float
        Gross weight (lb).
    """

    controls: Controls
    pitch_trim: float
    alpha_rad: float
    theta_rad: float
    airspeed_kts: float
    weight_lb: float


class FlightModel:
    """A JSBSim transport, loaded headless from :data:`AIRCRAFT_DATA_DIR` (opens no socket).

    Parameters
    ----------
    aircraft : str
        Key of :data:`AIRCRAFT` (``"737"`` or ``"A320"``).
    dt_s : float
        Integration step (s); default ``1 / FLIGHT_RATE_HZ``.
    """

    def __init__(self, aircraft: str = "737", dt_s: float = 1.0 / FLIGHT_RATE_HZ) -> None:
        if aircraft not in AIRCRAFT:
            raise ValueError(f"aircraft must be one of {sorted(AIRCRAFT)}, got {aircraft!r}")
        if not 0.0 < dt_s <= 0.02:
            raise ValueError(f"dt_s must be in (0, 0.02] s, got {dt_s}")
        self.info = AIRCRAFT[aircraft]
        self.dt_s = float(dt_s)
        root = Path(jsbsim.get_default_root_dir())
        jsbsim.FGJSBBase().debug_lvl = 0  # no banner on stdout
        fdm = jsbsim.FGFDMExec(None)
        fdm.set_debug_level(0)
        ok = fdm.load_model_with_paths(
            self.info.name, str(AIRCRAFT_DATA_DIR), str(root / "engine"), str(root / "systems")
        )
        if not ok:
            raise SimulationError(f"JSBSim could not load {AIRCRAFT_DATA_DIR / self.info.name}")
        fdm.set_dt(self.dt_s)
        self._fdm = fdm
        pm = fdm.get_property_manager()
        self._nodes = {name: pm.get_node(name) for name in _READ}
        missing = [n for n, node in self._nodes.items() if node is None]
        if missing:
            raise SimulationError(f"JSBSim model {self.info.name} lacks properties {missing}")
        self._n_engines = int(fdm.get_propulsion().get_num_engines())
        write = [
            "fcs/elevator-cmd-norm",
            "fcs/aileron-cmd-norm",
            "fcs/rudder-cmd-norm",
            "fcs/speedbrake-cmd-norm",
            "atmosphere/gust-north-fps",
            "atmosphere/gust-east-fps",
            "atmosphere/gust-down-fps",
            WAKE_MOMENT_PROPERTY,
        ] + [f"fcs/throttle-cmd-norm[{i}]" for i in range(self._n_engines)]
        self._wnodes = {name: pm.get_node(name) for name in write}
        if any(node is None for node in self._wnodes.values()):
            raise SimulationError(f"JSBSim model {self.info.name} lacks a control property")
        self._throttle_nodes = [self._wnodes[f"fcs/throttle-cmd-norm[{i}]"]
                                for i in range(self._n_engines)]  # fmt: skip
        self._controls = Controls()
        self._k = 0  # steps since the last (re)initialisation

    # -- set up ------------------------------------------------------------------------------

    def trim(
        self,
        *,
        altitude_ft: float,
        speed_kcas: float,
        heading_deg: float,
        weight_lb: float,
        latitude_deg: float = 47.0,
        longitude_deg: float = -122.0,
    ) -> TrimResult:
        """Trim in straight and level flight (engines running, gear up).

        Raises
        ------
        ConvergenceError
            If JSBSim's full trim fails or leaves the aircraft unsteady.
        """
        info = self.info
        if not info.min_weight_lb <= weight_lb <= info.max_weight_lb:
            raise ValueError(
                f"weight_lb must be in [{info.min_weight_lb:g}, {info.max_weight_lb:g}] for "
                f"the {info.name}, got {weight_lb:g}"
            )
        fdm = self._fdm
        fuel_lb = 0.0
        i = 0
        while self._fdm.get_property_manager().hasNode(f"propulsion/tank[{i}]/contents-lbs"):
            fuel_lb += fdm[f"propulsion/tank[{i}]/contents-lbs"]
            i += 1
        fdm["inertia/pointmass-weight-lbs[0]"] = (
            weight_lb - fdm["inertia/empty-weight-lbs"] - fuel_lb
        )
        # Order matters: position first, then speed / altitude / heading; set after the speed,
        # the latitude changes the meaning of the calibrated airspeed.
        fdm["ic/lat-geod-deg"] = latitude_deg
        fdm["ic/long-gc-deg"] = longitude_deg
        fdm["ic/h-sl-ft"] = altitude_ft
        fdm["ic/vc-kts"] = speed_kcas
        fdm["ic/gamma-deg"] = 0.0
        fdm["ic/psi-true-deg"] = heading_deg
        fdm["propulsion/set-running"] = -1
        fdm["gear/gear-cmd-norm"] = 0.0
        fdm["gear/gear-pos-norm"] = 0.0
        fdm["fcs/flap-cmd-norm"] = 0.0
        fdm["fcs/speedbrake-cmd-norm"] = 0.0
        for i in range(self._n_engines):
            fdm[f"fcs/throttle-cmd-norm[{i}]"] = 0.6
        fdm.run_ic()
        fdm.run()
        where = f"{info.name} at {weight_lb:g} lb, {altitude_ft:g} ft, {speed_kcas:g} KCAS"
        try:
            fdm.do_trim(1)
        except jsbsim.TrimFailureError as exc:
            raise ConvergenceError(f"JSBSim trim failed for the {where}") from exc
        throttle = fdm["fcs/throttle-cmd-norm[0]"]
        thrust = fdm["propulsion/engine[0]/thrust-lbs"]
        udot, wdot, qdot = (
            fdm["accelerations/udot-ft_sec2"],
            fdm["accelerations/wdot-ft_sec2"],
            fdm["accelerations/qdot-rad_sec2"],
        )
        if not (0.0 < throttle < 1.0 and thrust > 0.0):
            raise ConvergenceError(f"trim of the {where} needs throttle {throttle:.3f} (not 0-1)")
        if max(abs(udot), abs(wdot)) > 0.1 or abs(qdot) > 1e-3:
            raise ConvergenceError(
                f"trim of the {where} left udot={udot:.3g}, wdot={wdot:.3g} ft/s^2, "
                f"qdot={qdot:.3g} rad/s^2"
            )
        ctl = Controls(
            elevator=fdm["fcs/elevator-cmd-norm"],
            aileron=fdm["fcs/aileron-cmd-norm"],
            rudder=fdm["fcs/rudder-cmd-norm"],
            throttle=throttle,
            speedbrake=0.0,
        )
        self.set_controls(ctl)
        self._k = 0
        return TrimResult(
            controls=ctl,
            pitch_trim=fdm["fcs/pitch-trim-cmd-norm"],
            alpha_rad=fdm["aero/alpha-rad"],
            theta_rad=fdm["attitude/theta-rad"],
            airspeed_kts=fdm["velocities/vc-kts"],
            weight_lb=fdm["inertia/weight-lbs"],
        )

    def reinitialise_attitude(
        self,
        *,
        theta_rad: float,
        phi_rad: float,
        alpha_rad: float,
        omega_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> None:
        """Restart from the trimmed state in an upset attitude (the direct entry).

        JSBSim cannot trim in an upset, so after :meth:`trim` this sets ``ic/alpha``,
        ``ic/theta``, ``ic/phi`` and the body rates and re-runs the initial conditions; FCS
        commands, pitch trim and running engines are kept, the clock restarts at 0.
        """
        fdm = self._fdm
        fdm["ic/alpha-rad"] = alpha_rad
        fdm["ic/beta-rad"] = 0.0
        fdm["ic/theta-rad"] = theta_rad
        fdm["ic/phi-rad"] = phi_rad
        fdm["ic/p-rad_sec"], fdm["ic/q-rad_sec"], fdm["ic/r-rad_sec"] = omega_rad_s
        fdm.run_ic()
        self.set_controls(self._controls)
        self._k = 0

    # -- run ---------------------------------------------------------------------------------

    def set_controls(self, c: Controls) -> None:
        """Apply cockpit controls (clipped to their ranges)."""
        w = self._wnodes
        w["fcs/elevator-cmd-norm"].set_double_value(min(1.0, max(-1.0, c.elevator)))
        w["fcs/aileron-cmd-norm"].set_double_value(min(1.0, max(-1.0, c.aileron)))
        w["fcs/rudder-cmd-norm"].set_double_value(min(1.0, max(-1.0, c.rudder)))
        w["fcs/speedbrake-cmd-norm"].set_double_value(min(1.0, max(0.0, c.speedbrake)))
        throttle = min(1.0, max(0.0, c.throttle))
        for node in self._throttle_nodes:
            node.set_double_value(throttle)
        self._controls = c

    def set_gust_ned_fps(self, north: float, east: float, down: float) -> None:
        """Gust velocity in local NED axes (ft/s), added to the (zero) mean wind."""
        w = self._wnodes
        w["atmosphere/gust-north-fps"].set_double_value(north)
        w["atmosphere/gust-east-fps"].set_double_value(east)
        w["atmosphere/gust-down-fps"].set_double_value(down)

    def set_roll_moment_ftlb(self, moment: float) -> None:
        """External rolling moment about the body x axis (ft lbf; > 0 rolls right)."""
        self._wnodes[WAKE_MOMENT_PROPERTY].set_double_value(moment)

    def start_turbulence(
        self, turb_type: int, severity_index: int, wind_20ft_fps: float, seed: int
    ) -> None:
        """Switch on JSBSim's own turbulence from now on, seeded.

        Parameters
        ----------
        turb_type : int
            ``atmosphere/turb-type``: 3 MIL-F-8785C Dryden (JSBSim ``ttMilspec``), 4 the same
            spectrum discretised with the Tustin transform (``ttTustin``).
        severity_index : int
            ``atmosphere/turbulence/milspec/severity``: row of the probability-of-exceedance
            table (3: 1e-2 light, 4: 1e-3 moderate, 6: 1e-5 severe).
        wind_20ft_fps : float
            Wind speed 20 ft above ground (ft/s), which sets the intensity below 1000 ft AGL.
        seed : int
            ``simulation/randomseed``, in [1, 2**31 - 2] (0 and 2**31 - 1 repeat seed 1).
        """
        fdm = self._fdm
        fdm["simulation/randomseed"] = seed
        fdm["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = wind_20ft_fps
        fdm["atmosphere/turbulence/milspec/severity"] = severity_index
        fdm["atmosphere/turb-type"] = turb_type

    def step(self) -> FlightState:
        """Advance one integration step and return the new state."""
        if not self._fdm.run():
            raise SimulationError("JSBSim stopped")
        self._k += 1
        return self.state()

    def state(self) -> FlightState:
        """The current consistent sample (no one-frame lag)."""
        v = {name: node.get_double_value() for name, node in self._nodes.items()}
        if not math.isfinite(sum(v.values())):
            raise SimulationError(f"JSBSim state is not finite at t = {self._k * self.dt_s} s")
        m = v["inertia/mass-slugs"]
        fx, fy, fz = (v["forces/fbx-total-lbs"] / m, v["forces/fby-total-lbs"] / m,
                      v["forces/fbz-total-lbs"] / m)  # fmt: skip
        p, q, r = v["velocities/pi-rad_sec"], v["velocities/qi-rad_sec"], v["velocities/ri-rad_sec"]
        pd, qd, rd = (v["accelerations/pidot-rad_sec2"], v["accelerations/qidot-rad_sec2"],
                      v["accelerations/ridot-rad_sec2"])  # fmt: skip
        x, y, z = self.eyepoint_from_cg_ft(v)
        # omega x r, then omega_dot x r + omega x (omega x r)   (plain floats: np.cross is slow)
        wx, wy, wz = q * z - r * y, r * x - p * z, p * y - q * x
        ax = qd * z - rd * y + (q * wz - r * wy)
        ay = rd * x - pd * z + (r * wx - p * wz)
        az = pd * y - qd * x + (p * wy - q * wx)
        phi = v["attitude/phi-rad"]
        if phi > math.pi:
            phi -= 2.0 * math.pi
        return FlightState(
            t_s=self._k * self.dt_s,
            f_pilot_mps2=np.array([fx + ax, fy + ay, fz + az]) * FT_TO_M,
            f_cg_mps2=np.array([fx, fy, fz]) * FT_TO_M,
            omega_rad_s=np.array(
                [v["velocities/p-rad_sec"], v["velocities/q-rad_sec"], v["velocities/r-rad_sec"]]
            ),
            euler_rad=np.array([phi, v["attitude/theta-rad"], v["attitude/psi-rad"]]),
            alpha_rad=v["aero/alpha-rad"],
            beta_rad=v["aero/beta-rad"],
            gamma_rad=v["flight-path/gamma-rad"],
            airspeed_kts=v["velocities/vc-kts"],
            true_airspeed_mps=v["velocities/vt-fps"] * FT_TO_M,
            altitude_m=v["position/h-sl-ft"] * FT_TO_M,
            altitude_agl_m=v["position/h-agl-ft"] * FT_TO_M,
            nz_g=-fz * FT_TO_M / GRAVITY_MPS2,
        )

    def eyepoint_from_cg_ft(
        self, values: dict[str, float] | None = None
    ) -> tuple[float, float, float]:
        """Eyepoint minus CG in body axes (ft); structural x aft / z up -> body x fwd / z down."""
        v = values
        if v is None:
            v = {n: nd.get_double_value() for n, nd in self._nodes.items()}
        return (
            (v["inertia/cg-x-in"] - v["metrics/eyepoint-x-in"]) / 12.0,
            (v["metrics/eyepoint-y-in"] - v["inertia/cg-y-in"]) / 12.0,
            (v["inertia/cg-z-in"] - v["metrics/eyepoint-z-in"]) / 12.0,
        )

    def __getitem__(self, name: str) -> float:
        """Raw JSBSim property (for tests and diagnostics)."""
        return float(self._fdm[name])


_READ = (
    "simulation/sim-time-sec",
    "forces/fbx-total-lbs",
    "forces/fby-total-lbs",
    "forces/fbz-total-lbs",
    "inertia/mass-slugs",
    "inertia/cg-x-in",
    "inertia/cg-y-in",
    "inertia/cg-z-in",
    "metrics/eyepoint-x-in",
    "metrics/eyepoint-y-in",
    "metrics/eyepoint-z-in",
    "velocities/p-rad_sec",
    "velocities/q-rad_sec",
    "velocities/r-rad_sec",
    "velocities/pi-rad_sec",
    "velocities/qi-rad_sec",
    "velocities/ri-rad_sec",
    "accelerations/pidot-rad_sec2",
    "accelerations/qidot-rad_sec2",
    "accelerations/ridot-rad_sec2",
    "attitude/phi-rad",
    "attitude/theta-rad",
    "attitude/psi-rad",
    "aero/alpha-rad",
    "aero/beta-rad",
    "flight-path/gamma-rad",
    "velocities/vc-kts",
    "velocities/vt-fps",
    "position/h-sl-ft",
    "position/h-agl-ft",
)


if __name__ == "__main__":  # pragma: no cover - maintenance: python -m ...jsbsim_source
    for path in regenerate_aircraft_data():
        print(path)
