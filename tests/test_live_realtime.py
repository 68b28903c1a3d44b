"""Live runs fed over real UDP sockets on 127.0.0.1: a paced JSBSim flight, and fuzzed input."""

from __future__ import annotations

import json
import math
import random
import socket
import threading
import time
from pathlib import Path

import numpy as np

from stewart_twin.cli import main as cli_main
from stewart_twin.core.frames import FT_TO_M, GRAVITY_MPS2
from stewart_twin.live.jsbsim_feed import JSBSimFeed
from stewart_twin.live.protocols import CuePacket, encode_cue_line, encode_fgnetfdm
from stewart_twin.live.realtime import STALE, LiveConfig, run_live
from stewart_twin.live.receiver import Receiver
from stewart_twin.live.sender import FLAG_ENGAGED, FLAG_PARKING, decode_binary
from stewart_twin.platform.kinematics import GEOMETRY, leg_lengths
from stewart_twin.platform.safety import SafetyParams
from stewart_twin.viz.outputs import read_timeseries

ROD_MIN, ROD_MAX = GEOMETRY.rod_min_m, GEOMETRY.rod_max_m


def _free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def test_live_run_fed_by_paced_jsbsim_matches_its_cues_and_sends_the_legs(tmp_path: Path) -> None:
    port = _free_udp_port()
    out = tmp_path / "live"
    # the test's own socket for --send
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
    sink.bind(("127.0.0.1", 0))
    sink_port = sink.getsockname()[1]
    feed = JSBSimFeed(port, aileron_amp=0.3, elevator_amp=0.1)
    stop = threading.Event()
    thread = threading.Thread(target=feed.run, args=(12.0, stop), daemon=True)
    argv = ["live", "--listen", f"fgnetfdm://127.0.0.1:{port}", "--washout", "classical",
            "--out", str(out), "--duration-s", "3", "--park-ramp-s", "1", "--wait-s", "10",
            "--send", f"udp://127.0.0.1:{sink_port}", "--no-png", "--quiet"]  # fmt: skip
    timer = threading.Timer(0.3, thread.start)
    timer.start()
    try:
        assert cli_main(argv) == 0
    finally:
        stop.set()
        timer.cancel()
        if thread.is_alive():
            thread.join(5.0)
        feed.close()
    assert {p.name for p in out.iterdir()} >= {"timeseries.csv", "metrics.json", "run.rrd"}
    assert not [p for p in out.iterdir() if p.name.startswith(".staging")]
    header, data = read_timeseries(out / "timeseries.csv")
    col = {name: i for i, name in enumerate(header)}
    m = json.loads((out / "metrics.json").read_text())
    live = m["live"]
    assert live["ticks"] == data.shape[0] == 300
    assert live["packets"]["malformed"] == 0
    assert live["packets"]["accepted"] >= 250  # 100 Hz for 3 s (some may queue at the end)
    assert live["packet_to_leg_ms"]["n"] > 0 and live["input_age_ms"]["n"] > 0

    # every recorded cue is one JSBSim frame's own values (float32 transport), in flight order
    src = np.array(
        [
            [v["accelerations/a-pilot-x-ft_sec2"] * FT_TO_M,
             v["accelerations/a-pilot-y-ft_sec2"] * FT_TO_M,
             v["accelerations/a-pilot-z-ft_sec2"] * FT_TO_M,
             v["velocities/p-rad_sec"], v["velocities/q-rad_sec"], v["velocities/r-rad_sec"]]
            for v in (r.values for r in feed.records)
        ]
    )  # fmt: skip
    ac = data[:, [col[f"ac_{c}"] for c in ("fx_mps2", "fy_mps2", "fz_mps2", "p_rad_s",
                                           "q_rad_s", "r_rad_s")]]  # fmt: skip
    tol = np.array([1e-5, 1e-5, 1e-5, 2e-6, 2e-6, 2e-6])
    err = np.abs(ac[:, None, :] - src[None, :, :]) / tol  # (ticks, frames, 6)
    best = err.max(axis=2).argmin(axis=1)
    worst = err.max(axis=2).min(axis=1)
    assert worst.max() <= 1.0, f"cue not from any JSBSim frame (x tol {worst.max():.3g})"
    assert np.all(np.diff(best) >= 0)
    assert best[-1] - best[0] >= 250  # the cue followed the flight over ~3 s of frames
    # the flight moved the cues: a check of signal, not of constants
    assert np.ptp(ac[:, 3]) > 1e-2 and np.ptp(ac[:, 1]) > 1e-2
    assert -2.0 * GRAVITY_MPS2 < np.median(ac[:, 2]) < -0.5 * GRAVITY_MPS2

    # legs inside the rod stroke (commanded at 1 kHz and measured), park reached
    legs = m["legs"]
    assert legs["violations_cmd"] == 0 and legs["violations_measured"] == 0
    assert ROD_MIN < legs["min_m"] and legs["max_m"] < ROD_MAX
    assert m["park"]["parked"] is True

    # --send: one binary datagram per tick (and per park-tail period), legs as logged
    sink.settimeout(0.5)
    ticks = []
    try:
        while True:
            ticks.append(decode_binary(sink.recv(4096)))
    except TimeoutError:
        pass
    sink.close()
    n = data.shape[0]
    assert len(ticks) >= n + 1
    assert [t.seq for t in ticks] == list(range(len(ticks)))
    sent_legs = np.array([t.lengths_m for t in ticks[:n]])
    logged = data[:, [col[f"leg{i}_cmd_m"] for i in range(1, 7)]]
    np.testing.assert_array_equal(sent_legs, logged)
    np.testing.assert_allclose([t.t_s for t in ticks[:n]], data[:, col["t_s"]], atol=1e-12)
    engaged = sum(1 for t in ticks[:n] if t.flags & FLAG_ENGAGED)
    assert engaged == n - live["stale"]["ticks"] >= 0.9 * n
    assert all(t.flags == FLAG_PARKING for t in ticks[n:])
    np.testing.assert_allclose(ticks[-1].lengths_m, leg_lengths(np.zeros(6)), atol=1e-6)
    assert np.all((sent_legs > ROD_MIN) & (sent_legs < ROD_MAX))


def _fuzz_schedule(rng: random.Random) -> tuple[list[tuple[float, bytes]], dict[str, int], set]:
    """(send time s, datagram) list, the expected receiver counts and the valid cue tuples."""
    dt = 0.01
    events: list[tuple[float, bytes]] = []
    valid: set[tuple[float, ...]] = set()
    expect = dict.fromkeys(("malformed", "out_of_order", "duplicate", "restarts"), 0)

    def cue(t_src: float) -> CuePacket:
        w = 2.0 * math.pi * 0.3
        return CuePacket(t_src, 0.3 * math.sin(w * t_src), 0.1 * math.cos(w * t_src),
                         -GRAVITY_MPS2 + 0.3 * math.sin(w * t_src), 0.02 * math.sin(w * t_src),
                         0.02 * math.cos(w * t_src), 0.01 * math.sin(w * t_src))  # fmt: skip

    def good(at: float, t_src: float) -> None:
        pkt = cue(t_src)
        valid.add((pkt.fx_mps2, pkt.fy_mps2, pkt.fz_mps2, pkt.p_rad_s, pkt.q_rad_s, pkt.r_rad_s))
        events.append((at, encode_cue_line(pkt)))

    def bad(at: float, data: bytes) -> None:
        expect["malformed"] += 1
        events.append((at, data))

    t_src = 10.0
    n_send = 530  # 5.3 s of sender time
    for k in range(n_send):
        at = k * dt
        if 150 <= k < 350:
            continue  # a 2 s gap
        if k == 420:
            t_src = 3.0  # source restart: its clock jumps back by > 1 s
            expect["restarts"] += 1
        t_src += dt
        if 60 <= k < 80:  # NaN burst (0.2 s, shorter than the stale time)
            bad(at, f"{t_src!r},nan,0,-9.8,0,0,0".encode())
            continue
        if k % 37 == 5:
            bad(at, b"\xff" + bytes(rng.randrange(256) for _ in range(rng.randrange(1, 80))))
        if k % 53 == 7:
            bad(at, encode_cue_line(cue(t_src)).split(b",", 3)[0] + b",1,2")  # truncated
        if k % 41 == 9:
            bad(at, encode_fgnetfdm())  # another protocol's packet
        if k % 29 == 11 and k + 1 < n_send and not 149 <= k + 1 < 350 and k + 1 != 420:
            # reordered pair: k + 1 first, then k (late, dropped)
            good(at, t_src + dt)
            good(at, t_src)
            expect["out_of_order"] += 1
            t_src += dt
            continue
        good(at, t_src)
        if k % 31 == 13:
            good(at, t_src)  # duplicate
            expect["duplicate"] += 1
    return events, expect, valid


def test_fuzzed_input_no_crash_counts_park_and_reengage(tmp_path: Path) -> None:
    rng = random.Random(16)
    events, expect, valid = _fuzz_schedule(rng)
    rx = Receiver("line://127.0.0.1:0")
    dest = (rx.address.host, rx.address.port)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    stop = threading.Event()

    def send() -> None:
        t0 = time.perf_counter()
        for at, data in events:
            wait = t0 + at - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
            tx.sendto(data, dest)
        time.sleep(0.15)  # the loop drains the last datagrams, then stops (as on Ctrl-C)
        stop.set()

    thread = threading.Thread(target=send, daemon=True)
    timer = threading.Timer(0.2, thread.start)
    timer.start()
    # a short wash-out (0.5 s, lengthened by the layer if the pose needs it) so that the
    # platform parks within the 2 s gap even when a stall costs ticks
    safety = SafetyParams(park_ramp_s=0.5, engage_ramp_s=1.0)
    cfg = LiveConfig(washout="classical", stale_s=0.5, wait_s=10.0, safety=safety)
    try:
        res = run_live(rx, cfg, stop=stop)
    finally:
        timer.cancel()
        if thread.is_alive():
            thread.join(10.0)
        rx.close()
        tx.close()
    live = res.live
    pk = live["packets"]
    assert pk["received"] == len(events)
    assert pk["malformed"] == expect["malformed"]
    assert pk["out_of_order"] == expect["out_of_order"]
    assert pk["duplicate"] == expect["duplicate"]
    assert pk["source_restarts"] == expect["restarts"]
    assert live["stale"]["events"] == 1 and live["stale"]["reengaged"] == 1
    assert all(e.count("\n") == 0 for e in pk["first_errors"])

    run = res.run
    # only screened, valid cues reached the washout
    assert np.all(np.isfinite(run.aircraft))
    assert all(tuple(row) in valid for row in run.aircraft.tolist())
    # the gap: stale ticks, the safety layer washed out to park (gain 0) and re-engaged (gain 1)
    stale = np.flatnonzero(res.state == STALE)
    # 2 s gap minus the 0.5 s stale time (fewer ticks if a stall re-anchored the clock)
    assert 50 <= stale.size <= 170
    assert np.all(np.diff(stale) == 1)  # one stale episode
    gap_end = stale[-1]
    assert res.safety_gain[stale].min() == 0.0
    after = res.safety_gain[gap_end + 1 :]
    assert after[-1] == 1.0  # re-engaged
    k_full = int(np.argmax(after == 1.0))
    assert k_full >= 50 and np.all(np.diff(after[: k_full + 1]) >= 0.0)  # ramped, not stepped
    pose_at_park = run.limited_pose[stale[res.safety_gain[stale] == 0.0]]
    np.testing.assert_allclose(pose_at_park, 0.0, atol=1e-4)
    assert run.metrics["safety"]["fault_hold"] == 1
    # the platform never left its limits, and parked at the end
    legs = run.metrics["legs"]
    assert legs["violations_cmd"] == 0 and legs["violations_measured"] == 0
    assert ROD_MIN < legs["min_m"] and legs["max_m"] < ROD_MAX
    assert run.metrics["park"]["parked"] is True
    # the pose did move while engaged (the test is not of a parked platform)
    assert np.abs(run.limited_pose[: stale[0]]).max() > 1e-3


def test_live_cli_bad_input_is_one_line_and_exit_2(tmp_path: Path, capsys) -> None:
    out = tmp_path / "none"
    argv = ["live", "--listen", "tcp://127.0.0.1:5550", "--out", str(out), "--quiet"]
    assert cli_main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "scheme 'tcp'; allowed: fgnetfdm, xplane11" in err
    port = _free_udp_port()
    argv = ["live", "--listen", f"line://127.0.0.1:{port}", "--out", str(out), "--wait-s", "0.3",
            "--quiet"]  # fmt: skip
    assert cli_main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "no valid packet on line://127.0.0.1:" in err
    assert not out.exists()
    argv[-1:] = ["--send-format", "template:7:<Axis1a>", "--quiet"]
    assert cli_main(argv) == 2
    assert "--send-format 'template:7:<Axis1a>'; allowed" in capsys.readouterr().err
