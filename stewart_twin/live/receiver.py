"""Non-blocking UDP cue receiver: drained every tick, the newest valid packet wins.

Addresses are URLs ``SCHEME://HOST:PORT`` with a scheme of
:data:`stewart_twin.live.protocols.DECODERS` (``fgnetfdm``, ``xplane11``, ``xplane12``,
``line``). Without a host (``fgnetfdm://:5550``) the socket binds 127.0.0.1; another address
(``0.0.0.0`` included) must be named explicitly.

Bookkeeping (:class:`ReceiverCounters`):

* ``received``: datagrams read; ``malformed``: rejected by the decoder (wrong length, version,
  header, NaN, values beyond the file-cue bounds); ``headers``: cue-line header lines.
* For protocols that carry a time (the cue line): a packet whose time equals the last
  accepted one is a ``duplicate``, one whose time is earlier is ``out_of_order``; both are
  dropped. A time that jumps back by more than ``restart_jump_s``, or any jump back after the
  input was stale, is a source ``restart``: the receiver re-synchronises on it (accepts it and
  orders from it on) instead of dropping the new stream.
* FGNetFDM and X-Plane DATA carry no time: such packets are taken in arrival order.
* ``stale_events``: onsets of "no valid packet for ``stale_s``" (:meth:`Receiver.is_stale`).

Each accepted packet keeps its kernel receive time (``SO_TIMESTAMPNS``, CLOCK_REALTIME) so the
loop can report how old the cue it uses is.
"""

from __future__ import annotations

import socket
import struct
import time
from dataclasses import asdict, dataclass
from urllib.parse import urlsplit

from stewart_twin.core.errors import UserError
from stewart_twin.live.protocols import DECODERS, CuePacket, PacketError

__all__ = ["ListenAddress", "Received", "Receiver", "ReceiverCounters", "parse_udp_url"]

DEFAULT_HOST: str = "127.0.0.1"
"""Bind address when a URL names none."""
MAX_DATAGRAM_BYTES: int = 65535
_TIMESPEC = struct.Struct("@qq")


@dataclass(frozen=True)
class ListenAddress:
    """A parsed ``SCHEME://HOST:PORT``.

    Attributes
    ----------
    scheme : str
        Protocol (or ``udp`` for a send address).
    host : str
        IPv4 address or host name.
    port : int
        UDP port, 1..65535 (0 only where allowed: pick a free port).
    """

    scheme: str
    host: str
    port: int

    def url(self) -> str:
        """``scheme://host:port``."""
        return f"{self.scheme}://{self.host}:{self.port}"


def parse_udp_url(
    text: str, schemes: tuple[str, ...], option: str, allow_port0: bool = False
) -> ListenAddress:
    """Parse ``SCHEME://HOST:PORT``; the host defaults to 127.0.0.1.

    Raises
    ------
    UserError
        Unknown scheme, missing or bad port; the message names the option.
    """
    parts = urlsplit(text)
    if parts.scheme not in schemes:
        raise UserError(
            f"{option} {text!r}: scheme {parts.scheme!r}; allowed: {', '.join(schemes)}"
        )
    try:
        port = parts.port
    except ValueError:
        port = None
    lo = 0 if allow_port0 else 1
    if port is None or not lo <= port <= 65535 or parts.path not in ("", "/"):
        raise UserError(f"{option} {text!r}: need {parts.scheme}://HOST:PORT, port {lo}..65535")
    return ListenAddress(parts.scheme, parts.hostname or DEFAULT_HOST, int(port))


@dataclass
class ReceiverCounters:
    """Datagram counts of one receiver (see the module docstring)."""

    received: int = 0
    accepted: int = 0
    malformed: int = 0
    headers: int = 0
    out_of_order: int = 0
    duplicate: int = 0
    restarts: int = 0
    stale_events: int = 0

    def as_dict(self) -> dict[str, int]:
        """JSON-ready copy."""
        return asdict(self)


@dataclass(frozen=True)
class Received:
    """One accepted packet.

    Attributes
    ----------
    packet : CuePacket
        The decoded cues.
    seq : int
        Index among accepted packets (0, 1, ...).
    arrival_ns : int
        Kernel receive time (ns, CLOCK_REALTIME; the read time if the kernel gave none).
    read_s : float
        ``time.perf_counter()`` when the loop read it (s).
    restart : bool
        The source restarted with this packet (time jumped back).
    """

    packet: CuePacket
    seq: int
    arrival_ns: int
    read_s: float
    restart: bool = False


class Receiver:
    """Bound, non-blocking UDP socket with the decoder of one protocol.

    Parameters
    ----------
    listen : str or ListenAddress
        ``SCHEME://HOST:PORT``; port 0 picks a free port (see :attr:`address`).
    restart_jump_s : float
        A packet time this far (s) before the last accepted one is a source restart.
    max_errors : int
        Distinct decoder messages kept in :attr:`errors` (the first ones).
    """

    def __init__(
        self, listen: str | ListenAddress, restart_jump_s: float = 1.0, max_errors: int = 20
    ) -> None:
        addr = (
            listen
            if isinstance(listen, ListenAddress)
            else parse_udp_url(listen, tuple(DECODERS), "--listen", allow_port0=True)
        )
        self.scheme = addr.scheme
        self._decode = DECODERS[addr.scheme]
        self.restart_jump_s = float(restart_jump_s)
        self.counters = ReceiverCounters()
        self.errors: list[str] = []
        self._max_errors = int(max_errors)
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.bind((addr.host, addr.port))
        except OSError as exc:
            sock.close()
            raise UserError(f"--listen {addr.url()}: cannot bind: {exc.strerror}") from None
        sock.setblocking(False)
        self._kernel_ts = hasattr(socket, "SO_TIMESTAMPNS")
        if self._kernel_ts:
            try:
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_TIMESTAMPNS, 1)
            except OSError:
                self._kernel_ts = False
        self._sock = sock
        host, port = sock.getsockname()[:2]
        self.address = ListenAddress(addr.scheme, host, int(port))
        self._last_t: float | None = None
        self._last: Received | None = None
        self._stale = False
        self._seq = 0

    # ------------------------------------------------------------------ reading
    def _recv(self) -> tuple[bytes, int] | None:
        try:
            if self._kernel_ts:
                data, anc, _flags, _addr = self._sock.recvmsg(MAX_DATAGRAM_BYTES, 64)
                for level, kind, payload in anc:
                    if level == socket.SOL_SOCKET and kind == socket.SO_TIMESTAMPNS:
                        sec, nsec = _TIMESPEC.unpack_from(payload)
                        return data, sec * 1_000_000_000 + nsec
                return data, time.time_ns()
            return self._sock.recv(MAX_DATAGRAM_BYTES), time.time_ns()
        except (BlockingIOError, InterruptedError):
            return None
        except OSError:
            # e.g. ICMP errors surfacing on a UDP socket: nothing to read
            return None

    def _note_error(self, msg: str) -> None:
        if len(self.errors) < self._max_errors and msg not in self.errors:
            self.errors.append(msg)

    def poll(self, max_datagrams: int = 10_000) -> Received | None:
        """Read every queued datagram; return the newest accepted one of them (or ``None``).

        Never raises for bad input: bad datagrams are counted and their messages kept.
        """
        c = self.counters
        newest: Received | None = None
        restarted = False
        for _ in range(max_datagrams):
            got = self._recv()
            if got is None:
                break
            data, arrival_ns = got
            c.received += 1
            try:
                pkt = self._decode(data)
            except PacketError as exc:
                c.malformed += 1
                self._note_error(str(exc))
                continue
            except Exception as exc:  # a decoder must never take the loop down
                c.malformed += 1
                self._note_error(f"{self.scheme}: undecodable packet ({type(exc).__name__})")
                continue
            if pkt is None:
                c.headers += 1
                continue
            if pkt.t_s is not None and self._last_t is not None:
                if pkt.t_s == self._last_t:
                    c.duplicate += 1
                    continue
                if pkt.t_s < self._last_t:
                    if self._stale or self._last_t - pkt.t_s > self.restart_jump_s:
                        c.restarts += 1
                        restarted = True
                    else:
                        c.out_of_order += 1
                        continue
            self._last_t = pkt.t_s
            c.accepted += 1
            newest = Received(pkt, self._seq, arrival_ns, time.perf_counter(), restarted)
            self._seq += 1
        if newest is not None:
            self._last = newest
            self._stale = False
        return newest

    @property
    def last(self) -> Received | None:
        """The newest accepted packet so far."""
        return self._last

    def age_s(self, now_ns: int | None = None) -> float:
        """Time since the newest accepted packet arrived (s); ``inf`` before the first."""
        if self._last is None:
            return float("inf")
        now = time.time_ns() if now_ns is None else now_ns
        return (now - self._last.arrival_ns) * 1e-9

    def is_stale(self, stale_s: float, now_ns: int | None = None) -> bool:
        """Whether no packet arrived for ``stale_s``; counts each onset in ``stale_events``."""
        stale = self.age_s(now_ns) > stale_s
        if stale and not self._stale and self._last is not None:
            self.counters.stale_events += 1
        if stale:
            self._stale = True
        return stale

    def close(self) -> None:
        """Close the socket."""
        self._sock.close()

    def __enter__(self) -> Receiver:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
