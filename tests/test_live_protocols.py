"""Live-mode decoders, receiver and sender on real UDP sockets (127.0.0.1 only)."""

from __future__ import annotations

import math
import socket
import struct
import time

import numpy as np
import pytest

from stewart_twin.core.errors import UserError
from stewart_twin.core.frames import FT_TO_M, GRAVITY_MPS2
from stewart_twin.live.jsbsim_feed import JSBSimFeed
from stewart_twin.live.protocols import (
    F_BOUND_MPS2,
    FGNETFDM_SIZE,
    CuePacket,
    PacketError,
    decode_fgnetfdm,
    decode_line,
    decode_xplane11,
    decode_xplane12,
    encode_cue_line,
    encode_fgnetfdm,
    encode_xplane_data,
)
from stewart_twin.live.receiver import Receiver, parse_udp_url
from stewart_twin.live.sender import (
    BINARY_STRUCT,
    LegSender,
    decode_binary,
    parse_send_format,
    stroke_counts,
)
from stewart_twin.platform.safety import SafetyParams


def _recv_all(rx: Receiver, n: int, timeout_s: float = 2.0) -> None:
    t_end = time.monotonic() + timeout_s
    while rx.counters.received < n and time.monotonic() < t_end:
        rx.poll()
        time.sleep(0.001)


def test_fgnetfdm_from_real_jsbsim_matches_its_properties() -> None:
    with Receiver("fgnetfdm://127.0.0.1:0") as rx:
        feed = JSBSimFeed(rx.address.port, aileron_amp=0.3, elevator_amp=0.1)
        try:
            time.sleep(0.05)
            rx.poll()  # packets of the trim
            n0 = rx.counters.accepted
            worst = dict.fromkeys(("euler", "rates", "f"), 0.0)
            peak = dict.fromkeys(("p", "q", "r", "fy"), 0.0)
            for _ in range(300):  # 3 s of flight
                rec = feed.step()
                t_end = time.monotonic() + 1.0
                got = None
                while got is None and time.monotonic() < t_end:
                    got = rx.poll()
                assert got is not None, "no FGNetFDM packet from JSBSim"
                pkt, v = got.packet, rec.values
                euler = [v["attitude/phi-rad"], v["attitude/theta-rad"], v["attitude/psi-rad"]]
                if euler[0] > math.pi:
                    euler[0] -= 2.0 * math.pi
                rates = [v["velocities/p-rad_sec"], v["velocities/q-rad_sec"],
                         v["velocities/r-rad_sec"]]  # fmt: skip
                f = [v[f"accelerations/a-pilot-{a}-ft_sec2"] * FT_TO_M for a in "xyz"]
                worst["euler"] = max(worst["euler"], float(np.max(np.abs(pkt.euler_rad - euler))))
                worst["rates"] = max(worst["rates"], float(np.max(np.abs(pkt.omega_rad_s - rates))))
                worst["f"] = max(worst["f"], float(np.max(np.abs(pkt.f_mps2 - f))))
                for key, val in zip(("p", "q", "r"), rates, strict=True):
                    peak[key] = max(peak[key], abs(val))
                peak["fy"] = max(peak["fy"], abs(f[1]))
            assert rx.counters.accepted - n0 == 300
            assert rx.counters.malformed == 0
        finally:
            feed.close()
    # float32 transport: angles ~1e-7 rad, Euler-rate -> body-rate round trip ~1e-7 rad/s,
    # 32 ft/s^2 in float32 ~ 1e-6 m/s^2
    assert worst["euler"] < 1e-6
    assert worst["rates"] < 2e-6
    assert worst["f"] < 1e-5
    # the flight moved every rate channel (the comparison is not of zeros)
    assert min(peak["p"], peak["q"], peak["r"]) > 1e-3, peak
    assert abs(pkt.fz_mps2 + GRAVITY_MPS2) < 3.0


def test_fgnetfdm_rejects_length_version_and_nan() -> None:
    good = encode_fgnetfdm(phi_rad=0.2, theta_rad=0.1, psidot_rad_s=0.05)
    assert len(good) == FGNETFDM_SIZE == 408
    pkt = decode_fgnetfdm(good)
    # psidot only: p = -psidot sin(theta), q = psidot sin(phi) cos(theta), r = psidot cos cos
    s = np.float32
    assert pkt.p_rad_s == pytest.approx(-0.05 * math.sin(s(0.1)), rel=1e-6)
    assert pkt.q_rad_s == pytest.approx(0.05 * math.sin(s(0.2)) * math.cos(s(0.1)), rel=1e-6)
    assert pkt.r_rad_s == pytest.approx(0.05 * math.cos(s(0.2)) * math.cos(s(0.1)), rel=1e-6)
    assert pkt.fz_mps2 == pytest.approx(-GRAVITY_MPS2, rel=1e-6)
    with pytest.raises(PacketError, match=r"^fgnetfdm: packet length = 407 bytes; allowed: 408"):
        decode_fgnetfdm(good[:-1])
    with pytest.raises(PacketError, match=r"^fgnetfdm: version = 23; allowed: 24$"):
        decode_fgnetfdm(encode_fgnetfdm(version=23))
    with pytest.raises(PacketError, match=r"^fgnetfdm: phi = nan; allowed: finite$"):
        decode_fgnetfdm(encode_fgnetfdm(phi_rad=math.nan))
    absurd = 11.0 * GRAVITY_MPS2 / FT_TO_M
    with pytest.raises(PacketError, match=r"fz_mps2 = .*allowed: finite, \|value\| <= 98.0665"):
        decode_fgnetfdm(encode_fgnetfdm(a_pilot_fps2=(0.0, 0.0, -absurd)))
    assert issubclass(PacketError, UserError)
    # the screening bound is the file cues' (the safety layer's)
    assert SafetyParams().f_bound_mps2 == F_BOUND_MPS2


@pytest.mark.parametrize("version", [11, 12])
def test_xplane_data_rows_units_and_signs(version: int) -> None:
    p, q, r = 0.1, -0.2, 0.05
    rates = (q, p, r) if version == 11 else tuple(math.degrees(v) for v in (p, q, r))
    rows = {
        3: (1.0, 2.0),  # an unrelated row is ignored
        4: (0.5, -999.0, 1000.0, -999.0, 1.2, 0.1, -0.05, -999.0),
        16: rates,
        17: (10.0, -20.0, 270.0),
    }
    data = encode_xplane_data(rows)
    pkt = (decode_xplane11 if version == 11 else decode_xplane12)(data)
    g = GRAVITY_MPS2
    assert pkt.t_s is None
    np.testing.assert_allclose(pkt.f_mps2, [0.1 * g, -0.05 * g, -1.2 * g], rtol=1e-6)
    np.testing.assert_allclose(pkt.omega_rad_s, [p, q, r], rtol=1e-6)
    np.testing.assert_allclose(pkt.euler_rad, np.radians([-20.0, 10.0, 270.0]), rtol=1e-6)
    proto = f"xplane{version}"
    with pytest.raises(PacketError, match=rf"^{proto}: row 16 missing"):
        (decode_xplane11 if version == 11 else decode_xplane12)(encode_xplane_data({4: rows[4]}))
    with pytest.raises(PacketError, match=rf"^{proto}: packet length = 40 bytes"):
        (decode_xplane11 if version == 11 else decode_xplane12)(data[:40])
    with pytest.raises(PacketError, match=rf"^{proto}: header"):
        (decode_xplane11 if version == 11 else decode_xplane12)(b"RREF" + data[4:])


def test_cue_line_round_trip_header_and_errors() -> None:
    pkt = CuePacket(1.25, 0.5, -0.25, -9.81, 0.01, -0.02, 0.03, 0.1, 0.2, 0.3)
    assert decode_line(encode_cue_line(pkt)) == pkt
    assert decode_line(b"t_s,fx_mps2,fy_mps2,fz_mps2,p_rad_s,q_rad_s,r_rad_s\n") is None
    short = CuePacket(2.0, 0.0, 0.0, -9.81, 0.0, 0.0, 0.0)
    assert decode_line(encode_cue_line(short)) == short
    with pytest.raises(PacketError, match=r"^line: 5 fields; allowed: 7 or 10"):
        decode_line(b"1,2,3,4,5")
    with pytest.raises(PacketError, match=r"^line: q_rad_s = 'x'; allowed: a number$"):
        decode_line(b"1,0,0,-9.8,0,x,0")
    with pytest.raises(PacketError, match=r"^line: r_rad_s = inf; allowed: finite"):
        decode_line(b"1,0,0,-9.8,0,0,inf")
    with pytest.raises(PacketError, match=r"^line: p_rad_s = 13.0; allowed: finite, \|value\| <="):
        decode_line(b"1,0,0,-9.8,13,0,0")
    with pytest.raises(PacketError, match=r"^line: packet is not ASCII"):
        decode_line(b"\xff\xfe")


def test_receiver_counts_order_duplicates_restart_and_garbage() -> None:
    with Receiver("line://127.0.0.1:0") as rx:
        assert rx.address.host == "127.0.0.1"
        tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        dest = (rx.address.host, rx.address.port)

        def line(t: float) -> bytes:
            return encode_cue_line(CuePacket(t, 0.0, 0.0, -9.8, 0.0, 0.0, t))

        seq = [line(0.10), line(0.11), line(0.11), line(0.105), b"\x00garbage", line(0.12)]
        seq += [b"t_s,fx_mps2\n", line(0.13), b"1,2,nan,4,5,6,7", line(0.01)]  # restart
        seq += [line(0.02)]
        for d in seq:
            tx.sendto(d, dest)
        _recv_all(rx, len(seq))
        c = rx.counters
        assert (c.received, c.malformed, c.headers) == (len(seq), 2, 1)
        # 0.105 after 0.11, and 0.01, 0.02 after 0.13 are within the reordering window (1 s):
        # dropped, not a restart
        assert (c.duplicate, c.out_of_order, c.restarts) == (1, 3, 0)
        assert rx.last.packet.t_s == pytest.approx(0.13)
        # a jump back beyond the window is a restart: re-synchronised
        tx.sendto(line(5.0), dest)
        tx.sendto(line(1.0), dest)
        tx.sendto(line(1.01), dest)
        _recv_all(rx, len(seq) + 3)
        assert rx.counters.restarts == 1
        assert rx.last.packet.t_s == pytest.approx(1.01)
        assert rx.last.restart
        # stale: one event per onset
        assert rx.is_stale(0.0, now_ns=rx.last.arrival_ns + 10**9)
        assert rx.is_stale(0.0, now_ns=rx.last.arrival_ns + 2 * 10**9)
        assert rx.counters.stale_events == 1
        assert all(e.count("\n") == 0 and e.startswith("line: ") for e in rx.errors)
        tx.close()


def test_listen_url_defaults_to_localhost_and_rejects_bad_urls() -> None:
    assert parse_udp_url("fgnetfdm://:5550", ("fgnetfdm",), "--listen").host == "127.0.0.1"
    with pytest.raises(UserError, match=r"^--listen 'foo://1.2.3.4:1': scheme 'foo'"):
        Receiver("foo://1.2.3.4:1")
    with pytest.raises(UserError, match=r"need fgnetfdm://HOST:PORT"):
        Receiver("fgnetfdm://127.0.0.1")


def test_sender_binary_and_template_on_a_real_socket() -> None:
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(2.0)
    port = rx.getsockname()[1]
    legs = np.array([1.30, 1.45, 1.60, 1.75, 1.90, 1.6123])
    pose = np.array([0.01, -0.02, 0.03, 0.04, -0.05, 0.06])
    tx = LegSender(f"udp://127.0.0.1:{port}", "binary")
    tx.send(1.5, legs, pose, flags=1)
    tick = decode_binary(rx.recv(4096))
    assert (tick.seq, tick.flags, tick.t_s) == (0, 1, 1.5)
    np.testing.assert_array_equal(tick.lengths_m, legs)
    np.testing.assert_array_equal(tick.pose, pose)
    assert BINARY_STRUCT.size == 116
    tx.close()
    fmt = "template:16:<255><255><Axis1a><Axis2a><Axis3a><Axis4a><Axis5a><Axis6a>"
    tx = LegSender(f"udp://127.0.0.1:{port}", fmt)
    tx.send(0.0, legs, pose)
    data = rx.recv(4096)
    assert data[:2] == b"\xff\xff" and len(data) == 14
    counts = struct.unpack(">6H", data[2:])
    assert counts[0] == 0 and counts[4] == 65535
    assert counts[2] == round(0.5 * 65535)
    np.testing.assert_allclose(1.3 + 0.6 * np.array(counts) / 65535, legs, atol=0.6 / 65535)
    tx.close()
    tx = LegSender(f"udp://127.0.0.1:{port}", "template:8:R<Axis1>L<Axis2>\n")
    tx.send(0.0, legs, pose)
    assert rx.recv(4096) == f"R0L{stroke_counts(legs, 8)[1]}\n".encode()
    tx.close()
    rx.close()
    with pytest.raises(UserError, match=r"^--send-format 'template:12:<Axis1a>'; allowed"):
        parse_send_format("template:12:<Axis1a>")
    with pytest.raises(UserError, match=r"no <AxisK>"):
        parse_send_format("template:8:<255>")
