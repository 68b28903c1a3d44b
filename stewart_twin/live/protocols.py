"""Decoders of flight-simulator UDP packets into pilot-station cues (SI, aircraft axes).

Every decoder takes one datagram (``bytes``) and returns a :class:`CuePacket` in the project's
convention: body axes x forward, y right, z down; specific force at rest / in level flight
``(0, 0, -g)``; body rates p, q, r (rad/s); Z-Y-X Euler angles phi, theta, psi (rad). A bad
datagram raises :class:`PacketError` with a one-line message naming the protocol, the field and
what is allowed. Values are screened with the same bounds as file cues (the safety layer's
:class:`~stewart_twin.platform.safety.SafetyParams` ``f_bound_mps2`` (10 g) and
``omega_bound_rad_s`` (720 deg/s), as used by
:func:`~stewart_twin.platform.safety.validate_cues`); angles and times must be finite.

FGNetFDM (``fgnetfdm``)
-----------------------
The FlightGear native FDM packet, version 24, that JSBSim sends with an output directive
``<output type="FLIGHTGEAR" protocol="UDP" port="..." rate="...">``: 408 bytes, every field
big-endian (:data:`FGNETFDM_STRUCT`). Used fields (byte offset, unit): 36/40/44 phi, theta, psi
(f32 rad); 56/60/64 phidot, thetadot, psidot (f32 rad/s, *Euler-angle rates*); 100/104/108
A_X/A_Y/A_Z_pilot (f32 ft/s^2, specific force at the pilot in body axes, -32.2 ft/s^2 on z at
rest). Body rates come from the Euler rates (exact kinematics)::

    p = phidot - psidot sin(theta)
    q = thetadot cos(phi) + psidot sin(phi) cos(theta)
    r = -thetadot sin(phi) + psidot cos(phi) cos(theta)

The packet carries no simulation time (JSBSim writes a constant ``cur_time`` and ``warp`` 0),
so ``t_s`` is ``None``: the receiver orders such packets by arrival.

X-Plane ``DATA`` (``xplane11``, ``xplane12``)
---------------------------------------------
``b"DATA"`` plus one internal byte, then 36-byte records (little-endian int32 row index and
eight float32 values; -999 means "no data"). Rows read (value positions 0-based):

* row 4 "G-loads": values 4, 5, 6 = normal, axial, side load factor (g). Converted as
  ``fz = -g n_normal`` (1 g in level flight -> ``-g``), ``fx = +g n_axial`` (forward
  acceleration positive), ``fy = +g n_side`` (towards the right wing positive).
* row 16 "angular velocities": X-Plane 11 sends Q, P, R in rad/s; X-Plane 12 sends P, Q, R
  in deg/s (choose the version with the scheme name).
* row 17 "pitch, roll, headings": values 0, 1, 2 = pitch, roll, true heading (deg).

Rows 4 and 16 are required, row 17 optional; other rows are ignored. The packet carries no
time, so ``t_s`` is ``None``.

Cue line (``line``)
-------------------
One ASCII/UTF-8 line in the cue CSV schema of :mod:`stewart_twin.cues.csv_source`:
``t_s,fx_mps2,fy_mps2,fz_mps2,p_rad_s,q_rad_s,r_rad_s[,phi_rad,theta_rad,psi_rad]`` (7 or 10
numbers, comma separated, an optional trailing newline). The header line itself is accepted
and yields ``None`` (:func:`decode_line` callers skip it).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from stewart_twin.core.errors import UserError
from stewart_twin.core.frames import FT_TO_M, GRAVITY_MPS2
from stewart_twin.platform.safety import SafetyParams

F64 = NDArray[np.float64]

__all__ = [
    "CUE_LINE_COLUMNS",
    "DECODERS",
    "FGNETFDM_SIZE",
    "FGNETFDM_STRUCT",
    "FGNETFDM_VERSION",
    "CuePacket",
    "PacketError",
    "body_rates_from_euler_rates",
    "decode_fgnetfdm",
    "decode_line",
    "decode_xplane11",
    "decode_xplane12",
    "encode_cue_line",
    "encode_fgnetfdm",
    "encode_xplane_data",
]

_SCREEN = SafetyParams()
F_BOUND_MPS2: float = _SCREEN.f_bound_mps2
"""Largest accepted specific-force component (m/s^2): the file-cue bound."""
OMEGA_BOUND_RAD_S: float = _SCREEN.omega_bound_rad_s
"""Largest accepted body-rate component (rad/s): the file-cue bound."""
T_BOUND_S: float = 1e9
"""Largest accepted packet time magnitude (s), so that time arithmetic stays exact enough."""


class PacketError(UserError):
    """A datagram that cannot be decoded or fails screening; one line naming protocol and field."""


@dataclass(frozen=True)
class CuePacket:
    """Pilot-station cues of one datagram (SI, aircraft body axes x fwd, y right, z down).

    Attributes
    ----------
    t_s : float or None
        Source time (s) if the protocol carries one.
    fx_mps2, fy_mps2, fz_mps2 : float
        Specific force at the pilot (m/s^2); ``(0, 0, -g)`` at rest.
    p_rad_s, q_rad_s, r_rad_s : float
        Body rates (rad/s).
    phi_rad, theta_rad, psi_rad : float or None
        Euler angles (rad), if sent.
    """

    t_s: float | None
    fx_mps2: float
    fy_mps2: float
    fz_mps2: float
    p_rad_s: float
    q_rad_s: float
    r_rad_s: float
    phi_rad: float | None = None
    theta_rad: float | None = None
    psi_rad: float | None = None

    @property
    def f_mps2(self) -> F64:
        """Specific force (3,) (m/s^2)."""
        return np.array([self.fx_mps2, self.fy_mps2, self.fz_mps2])

    @property
    def omega_rad_s(self) -> F64:
        """Body rates (3,) (rad/s)."""
        return np.array([self.p_rad_s, self.q_rad_s, self.r_rad_s])

    @property
    def euler_rad(self) -> F64 | None:
        """Euler angles (3,) (rad) or ``None``."""
        if self.phi_rad is None or self.theta_rad is None or self.psi_rad is None:
            return None
        return np.array([self.phi_rad, self.theta_rad, self.psi_rad])


def _screen(protocol: str, pkt: CuePacket) -> CuePacket:
    """Raise :class:`PacketError` for the first non-finite or implausible field of ``pkt``."""
    checks: list[tuple[str, float | None, float, str]] = [
        ("t_s", pkt.t_s, T_BOUND_S, "s"),
        ("fx_mps2", pkt.fx_mps2, F_BOUND_MPS2, "m/s^2"),
        ("fy_mps2", pkt.fy_mps2, F_BOUND_MPS2, "m/s^2"),
        ("fz_mps2", pkt.fz_mps2, F_BOUND_MPS2, "m/s^2"),
        ("p_rad_s", pkt.p_rad_s, OMEGA_BOUND_RAD_S, "rad/s"),
        ("q_rad_s", pkt.q_rad_s, OMEGA_BOUND_RAD_S, "rad/s"),
        ("r_rad_s", pkt.r_rad_s, OMEGA_BOUND_RAD_S, "rad/s"),
        ("phi_rad", pkt.phi_rad, math.inf, "rad"),
        ("theta_rad", pkt.theta_rad, math.inf, "rad"),
        ("psi_rad", pkt.psi_rad, math.inf, "rad"),
    ]
    for name, value, bound, unit in checks:
        if value is None:
            continue
        if not (math.isfinite(value) and abs(value) <= bound):
            rng = f"finite, |value| <= {bound:.6g} {unit}" if math.isfinite(bound) else "finite"
            raise PacketError(f"{protocol}: {name} = {value!r}; allowed: {rng}")
    return pkt


def body_rates_from_euler_rates(
    phi: float, theta: float, phidot: float, thetadot: float, psidot: float
) -> tuple[float, float, float]:
    """Body rates p, q, r (rad/s) from Z-Y-X Euler angles (rad) and their rates (rad/s)."""
    sf, cf = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    p = phidot - psidot * st
    q = thetadot * cf + psidot * sf * ct
    r = -thetadot * sf + psidot * cf * ct
    return p, q, r


# --------------------------------------------------------------------------------------------
# FGNetFDM v24
# --------------------------------------------------------------------------------------------

FGNETFDM_VERSION: int = 24
"""FlightGear ``FG_NET_FDM_VERSION`` sent by JSBSim 1.2.2 and later."""
FGNETFDM_STRUCT: struct.Struct = struct.Struct(">2I3d22fI4I36fI4fI3I9fIi11f")
"""The whole v24 packet, big-endian (no hidden padding)."""
FGNETFDM_SIZE: int = FGNETFDM_STRUCT.size
"""408 bytes."""
_FG_ATT = struct.Struct(">3f")  # phi, theta, psi at 36
_FG_RATES = struct.Struct(">3f")  # phidot, thetadot, psidot at 56
_FG_ACC = struct.Struct(">3f")  # A_X/Y/Z_pilot at 100
_FG_FIELDS = (
    "version", "padding", "longitude", "latitude", "altitude", "agl", "phi", "theta", "psi",
    "alpha", "beta", "phidot", "thetadot", "psidot", "vcas", "climb_rate", "v_north", "v_east",
    "v_down", "v_body_u", "v_body_v", "v_body_w", "A_X_pilot", "A_Y_pilot", "A_Z_pilot",
)  # fmt: skip


def decode_fgnetfdm(data: bytes) -> CuePacket:
    """Decode one FGNetFDM v24 datagram (see the module docstring).

    Raises
    ------
    PacketError
        Wrong length, wrong version, non-finite or implausible values.
    """
    if len(data) != FGNETFDM_SIZE:
        raise PacketError(
            f"fgnetfdm: packet length = {len(data)} bytes; allowed: {FGNETFDM_SIZE} (version 24)"
        )
    (version,) = struct.unpack_from(">I", data, 0)
    if version != FGNETFDM_VERSION:
        raise PacketError(f"fgnetfdm: version = {version}; allowed: {FGNETFDM_VERSION}")
    phi, theta, psi = _FG_ATT.unpack_from(data, 36)
    phidot, thetadot, psidot = _FG_RATES.unpack_from(data, 56)
    ax, ay, az = _FG_ACC.unpack_from(data, 100)
    for name, v in (("phi", phi), ("theta", theta), ("phidot", phidot),
                    ("thetadot", thetadot), ("psidot", psidot)):  # fmt: skip
        if not math.isfinite(v):
            raise PacketError(f"fgnetfdm: {name} = {v!r}; allowed: finite")
    p, q, r = body_rates_from_euler_rates(phi, theta, phidot, thetadot, psidot)
    if phi > math.pi:
        phi -= 2.0 * math.pi
    pkt = CuePacket(
        t_s=None,
        fx_mps2=ax * FT_TO_M,
        fy_mps2=ay * FT_TO_M,
        fz_mps2=az * FT_TO_M,
        p_rad_s=p,
        q_rad_s=q,
        r_rad_s=r,
        phi_rad=phi,
        theta_rad=theta,
        psi_rad=psi,
    )
    return _screen("fgnetfdm", pkt)


def encode_fgnetfdm(
    *,
    phi_rad: float = 0.0,
    theta_rad: float = 0.0,
    psi_rad: float = 0.0,
    phidot_rad_s: float = 0.0,
    thetadot_rad_s: float = 0.0,
    psidot_rad_s: float = 0.0,
    a_pilot_fps2: tuple[float, float, float] = (0.0, 0.0, -GRAVITY_MPS2 / FT_TO_M),
    version: int = FGNETFDM_VERSION,
) -> bytes:
    """A v24 FGNetFDM datagram with the cue fields set (others zero), for tests and tools.

    Angles in rad, Euler-angle rates in rad/s, pilot accelerations in ft/s^2 (body axes).
    """
    counts: list[str] = []
    num = ""
    for ch in FGNETFDM_STRUCT.format.lstrip(">"):
        if ch.isdigit():
            num += ch
        else:
            counts.extend([ch] * int(num or "1"))
            num = ""
    values = [0.0 if c in "fd" else 0 for c in counts]
    idx = {name: i for i, name in enumerate(_FG_FIELDS)}
    values[idx["version"]] = int(version)
    values[idx["phi"]], values[idx["theta"]], values[idx["psi"]] = phi_rad, theta_rad, psi_rad
    values[idx["phidot"]] = phidot_rad_s
    values[idx["thetadot"]] = thetadot_rad_s
    values[idx["psidot"]] = psidot_rad_s
    for name, v in zip(("A_X_pilot", "A_Y_pilot", "A_Z_pilot"), a_pilot_fps2, strict=True):
        values[idx[name]] = v
    return FGNETFDM_STRUCT.pack(*values)


# --------------------------------------------------------------------------------------------
# X-Plane DATA
# --------------------------------------------------------------------------------------------

XPLANE_ROW_GLOADS: int = 4
XPLANE_ROW_RATES: int = 16
XPLANE_ROW_ATTITUDE: int = 17
XPLANE_NO_DATA: float = -999.0
_XP_RECORD = struct.Struct("<i8f")


def _decode_xplane(data: bytes, version: int) -> CuePacket:
    proto = f"xplane{version}"
    if len(data) < 5 or data[:4] != b"DATA":
        raise PacketError(f"{proto}: header = {bytes(data[:5])!r}; allowed: b'DATA' + 1 byte")
    body = len(data) - 5
    if body == 0 or body % _XP_RECORD.size:
        raise PacketError(
            f"{proto}: packet length = {len(data)} bytes; allowed: 5 + a positive multiple of "
            f"{_XP_RECORD.size}"
        )
    rows: dict[int, tuple[float, ...]] = {}
    for off in range(5, len(data), _XP_RECORD.size):
        index, *vals = _XP_RECORD.unpack_from(data, off)
        rows[index] = tuple(vals)
    for row in (XPLANE_ROW_GLOADS, XPLANE_ROW_RATES):
        if row not in rows:
            raise PacketError(f"{proto}: row {row} missing; allowed: rows 4 and 16 required")

    def value(row: int, i: int, name: str) -> float:
        v = rows[row][i]
        if v == XPLANE_NO_DATA:
            raise PacketError(f"{proto}: row {row} {name} = -999 (no data); allowed: a value")
        return v

    g = GRAVITY_MPS2
    n_normal = value(XPLANE_ROW_GLOADS, 4, "normal load factor")
    n_axial = value(XPLANE_ROW_GLOADS, 5, "axial load factor")
    n_side = value(XPLANE_ROW_GLOADS, 6, "side load factor")
    if version == 11:
        q = value(XPLANE_ROW_RATES, 0, "Q")
        p = value(XPLANE_ROW_RATES, 1, "P")
        r = value(XPLANE_ROW_RATES, 2, "R")
    else:
        p = math.radians(value(XPLANE_ROW_RATES, 0, "P"))
        q = math.radians(value(XPLANE_ROW_RATES, 1, "Q"))
        r = math.radians(value(XPLANE_ROW_RATES, 2, "R"))
    phi = theta = psi = None
    if XPLANE_ROW_ATTITUDE in rows:
        theta = math.radians(value(XPLANE_ROW_ATTITUDE, 0, "pitch"))
        phi = math.radians(value(XPLANE_ROW_ATTITUDE, 1, "roll"))
        psi = math.radians(value(XPLANE_ROW_ATTITUDE, 2, "true heading"))
    pkt = CuePacket(None, g * n_axial, g * n_side, -g * n_normal, p, q, r, phi, theta, psi)
    return _screen(proto, pkt)


def decode_xplane11(data: bytes) -> CuePacket:
    """Decode an X-Plane 11 ``DATA`` datagram (rates Q, P, R in rad/s)."""
    return _decode_xplane(data, 11)


def decode_xplane12(data: bytes) -> CuePacket:
    """Decode an X-Plane 12 ``DATA`` datagram (rates P, Q, R in deg/s)."""
    return _decode_xplane(data, 12)


def encode_xplane_data(rows: dict[int, tuple[float, ...]]) -> bytes:
    """A ``DATA`` datagram of ``{row: values}`` (up to 8 values per row, -999 pads)."""
    out = bytearray(b"DATA\x00")
    for index, vals in rows.items():
        padded = list(vals)[:8] + [XPLANE_NO_DATA] * (8 - min(8, len(vals)))
        out += _XP_RECORD.pack(int(index), *padded)
    return bytes(out)


# --------------------------------------------------------------------------------------------
# Cue line
# --------------------------------------------------------------------------------------------

CUE_LINE_COLUMNS: tuple[str, ...] = (
    "t_s", "fx_mps2", "fy_mps2", "fz_mps2", "p_rad_s", "q_rad_s", "r_rad_s",
    "phi_rad", "theta_rad", "psi_rad",
)  # fmt: skip
"""Columns of the cue line (the first 7 required, the Euler angles optional)."""
MAX_LINE_BYTES: int = 1024
"""Longest accepted cue line (bytes)."""


def decode_line(data: bytes) -> CuePacket | None:
    """Decode one cue line; ``None`` for the header line.

    Raises
    ------
    PacketError
        Too long, not text, wrong number of fields, a field that is not a finite number in
        range.
    """
    if len(data) > MAX_LINE_BYTES:
        raise PacketError(f"line: packet length = {len(data)} bytes; allowed: <= {MAX_LINE_BYTES}")
    try:
        text = data.decode("ascii").strip()
    except UnicodeDecodeError:
        raise PacketError("line: packet is not ASCII text; allowed: one CSV line") from None
    cells = [c.strip() for c in text.split(",")]
    if cells[0] == "t_s":
        return None
    if len(cells) not in (7, 10):
        raise PacketError(
            f"line: {len(cells)} fields; allowed: 7 or 10 ({','.join(CUE_LINE_COLUMNS)})"
        )
    vals: list[float] = []
    for name, cell in zip(CUE_LINE_COLUMNS, cells, strict=False):
        try:
            vals.append(float(cell))
        except ValueError:
            raise PacketError(f"line: {name} = {cell[:20]!r}; allowed: a number") from None
    pkt = CuePacket(*vals)  # type: ignore[arg-type]
    return _screen("line", pkt)


def encode_cue_line(pkt: CuePacket) -> bytes:
    """The cue line of ``pkt`` (``repr`` floats, so decoding is exact)."""
    vals = [pkt.t_s if pkt.t_s is not None else 0.0, pkt.fx_mps2, pkt.fy_mps2, pkt.fz_mps2,
            pkt.p_rad_s, pkt.q_rad_s, pkt.r_rad_s]  # fmt: skip
    euler = pkt.euler_rad
    if euler is not None:
        vals += [float(v) for v in euler]
    return (",".join(repr(float(v)) for v in vals) + "\n").encode("ascii")


Decoder = Callable[[bytes], "CuePacket | None"]

DECODERS: dict[str, Decoder] = {
    "fgnetfdm": decode_fgnetfdm,
    "xplane11": decode_xplane11,
    "xplane12": decode_xplane12,
    "line": decode_line,
}
"""Decoders by URL scheme of ``--listen``."""
