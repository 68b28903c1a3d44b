"""Leg lengths and pose out over UDP each tick, in a binary or a motion-rig template format.

``--send udp://HOST:PORT`` with ``--send-format``:

``binary`` (default): one datagram per tick, little-endian, :data:`BINARY_STRUCT`
(``<4sHHId6d6d``, 116 bytes)::

    offset  type      field
    0       4 bytes   magic b"STWL"
    4       uint16    format version (1)
    6       uint16    flags: bit 0 engaged (a fresh cue drives the washout), bit 1 parking
                      or parked
    8       uint32    sequence number (0, 1, ... per tick, wraps at 2^32)
    12      float64   loop time t_s (s since the live run started)
    20      6 float64 leg length set-points leg1..leg6 (m)
    68      6 float64 commanded pose x, y, z (m), roll, pitch, yaw (rad), aircraft convention
                      relative to neutral (z down), as limited by the safety layer

``template:BITS:TEXT``: the kind of string FlyPT Mover / SimTools send to rig controllers.
``TEXT`` is copied byte by byte except for the tags:

* ``<N>``: one byte of value N (0..255), e.g. ``<255><255>`` as a frame start;
* ``<AxisKa>`` (K = 1..6): leg K's stroke position as an unsigned integer of ``BITS`` bits
  (8, 16, 24 or 32), big-endian, ``round((L - rod_min) / (rod_max - rod_min) * (2^BITS - 1))``;
  0 is the fully retracted rod (1.30 m), ``2^BITS - 1`` fully extended (1.90 m);
* ``<AxisK>``: the same integer as decimal ASCII text.

Example: ``template:16:<255><255><Axis1a><Axis2a><Axis3a><Axis4a><Axis5a><Axis6a>`` gives 14
bytes per tick.
"""

from __future__ import annotations

import math
import re
import socket
import struct
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stewart_twin.core.errors import UserError
from stewart_twin.live.receiver import ListenAddress, parse_udp_url
from stewart_twin.platform.kinematics import GEOMETRY

F64 = NDArray[np.float64]

__all__ = [
    "BINARY_STRUCT",
    "LegSender",
    "SendFormat",
    "decode_binary",
    "parse_send_format",
    "stroke_counts",
]

BINARY_MAGIC: bytes = b"STWL"
BINARY_VERSION: int = 1
BINARY_STRUCT: struct.Struct = struct.Struct("<4sHHId6d6d")
"""The binary tick datagram (116 bytes)."""
FLAG_ENGAGED: int = 1
FLAG_PARKING: int = 2
TEMPLATE_BITS: tuple[int, ...] = (8, 16, 24, 32)
_TAG = re.compile(r"<(\d{1,3})>|<Axis([1-6])(a?)>")


@dataclass(frozen=True)
class SendFormat:
    """A parsed ``--send-format``.

    Attributes
    ----------
    kind : str
        ``"binary"`` or ``"template"``.
    bits : int
        Bit depth of template axis values.
    parts : tuple
        Template pieces: ``("bytes", b"...")`` or ``("axis", k, binary)`` (k 0-based).
    text : str
        The template text as given.
    """

    kind: str
    bits: int = 16
    parts: tuple[tuple, ...] = ()
    text: str = ""


def parse_send_format(text: str) -> SendFormat:
    """Parse ``binary`` or ``template:BITS:TEXT``.

    Raises
    ------
    UserError
        Anything else; the message names the option and what is allowed.
    """
    if text == "binary":
        return SendFormat("binary")
    head, _, rest = text.partition(":")
    bits_txt, sep, body = rest.partition(":")
    allowed = "allowed: binary or template:BITS:TEXT, BITS one of 8, 16, 24, 32"
    if head != "template" or not sep or bits_txt not in {str(b) for b in TEMPLATE_BITS}:
        raise UserError(f"--send-format {text!r}; {allowed}")
    parts: list[tuple] = []
    pos = 0
    for m in _TAG.finditer(body):
        if m.start() > pos:
            parts.append(("bytes", body[pos : m.start()].encode("latin-1")))
        if m.group(1) is not None:
            value = int(m.group(1))
            if value > 255:
                raise UserError(f"--send-format: byte tag <{value}>; allowed: <0> .. <255>")
            parts.append(("bytes", bytes([value])))
        else:
            parts.append(("axis", int(m.group(2)) - 1, m.group(3) == "a"))
        pos = m.end()
    if pos < len(body):
        parts.append(("bytes", body[pos:].encode("latin-1")))
    if not any(p[0] == "axis" for p in parts):
        raise UserError(f"--send-format {text!r}: no <AxisK> or <AxisKa> tag (K = 1..6)")
    return SendFormat("template", int(bits_txt), tuple(parts), body)


def stroke_counts(lengths_m: ArrayLike, bits: int) -> list[int]:
    """Leg lengths (m) as stroke positions 0 .. 2^bits - 1 (rounded, clipped)."""
    lo, hi = GEOMETRY.rod_min_m, GEOMETRY.rod_max_m
    full = (1 << bits) - 1
    out = []
    for v in np.asarray(lengths_m, dtype=float).tolist():
        s = (v - lo) / (hi - lo) if math.isfinite(v) else 0.0
        out.append(int(min(max(round(s * full), 0), full)))
    return out


def encode_tick(
    fmt: SendFormat, seq: int, t_s: float, lengths_m: ArrayLike, pose: ArrayLike, flags: int
) -> bytes:
    """One datagram of ``fmt`` (see the module docstring)."""
    if fmt.kind == "binary":
        legs = [float(v) for v in np.asarray(lengths_m, dtype=float)]
        p = [float(v) for v in np.asarray(pose, dtype=float)]
        return BINARY_STRUCT.pack(
            BINARY_MAGIC, BINARY_VERSION, flags, seq & 0xFFFFFFFF, float(t_s), *legs, *p
        )
    counts = stroke_counts(lengths_m, fmt.bits)
    nbytes = fmt.bits // 8
    out = bytearray()
    for part in fmt.parts:
        if part[0] == "bytes":
            out += part[1]
        elif part[2]:
            out += counts[part[1]].to_bytes(nbytes, "big")
        else:
            out += str(counts[part[1]]).encode("ascii")
    return bytes(out)


@dataclass(frozen=True)
class BinaryTick:
    """A decoded binary tick datagram (fields as in the module docstring)."""

    version: int
    flags: int
    seq: int
    t_s: float
    lengths_m: F64
    pose: F64


def decode_binary(data: bytes) -> BinaryTick:
    """Decode a binary tick datagram.

    Raises
    ------
    ValueError
        Wrong length or magic.
    """
    if len(data) != BINARY_STRUCT.size:
        raise ValueError(f"binary tick: {len(data)} bytes; expected {BINARY_STRUCT.size}")
    magic, version, flags, seq, t, *rest = BINARY_STRUCT.unpack(data)
    if magic != BINARY_MAGIC:
        raise ValueError(f"binary tick: magic {magic!r}; expected {BINARY_MAGIC!r}")
    return BinaryTick(version, flags, seq, t, np.array(rest[:6]), np.array(rest[6:]))


class LegSender:
    """Connected UDP socket sending one datagram per tick; never raises while running.

    Parameters
    ----------
    target : str
        ``udp://HOST:PORT``.
    fmt : SendFormat or str
        Output format.
    """

    def __init__(self, target: str, fmt: SendFormat | str = "binary") -> None:
        self.target: ListenAddress = parse_udp_url(target, ("udp",), "--send")
        self.format = parse_send_format(fmt) if isinstance(fmt, str) else fmt
        self.sent = 0
        self.errors = 0
        self._seq = 0
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.connect((self.target.host, self.target.port))
        except OSError as exc:
            sock.close()
            raise UserError(f"--send {target}: cannot open: {exc.strerror}") from None
        sock.setblocking(False)
        self._sock = sock

    def send(self, t_s: float, lengths_m: ArrayLike, pose: ArrayLike, flags: int = 0) -> None:
        """Send one tick (counted in ``sent`` or ``errors``)."""
        data = encode_tick(self.format, self._seq, t_s, lengths_m, pose, flags)
        self._seq += 1
        try:
            self._sock.send(data)
            self.sent += 1
        except OSError:
            self.errors += 1

    def close(self) -> None:
        """Close the socket."""
        self._sock.close()
