"""Benchmark and characterise the MuJoCo twin.

Usage::

    .venv/bin/python tools/bench_twin.py            # speed: simulated s per wall s
    .venv/bin/python tools/bench_twin.py --servo    # also the servo frequency response

Speed: physics at the model's timestep (1 ms), leg commands at 100 Hz from IK of a 0.5 Hz
multi-axis pose trajectory (IK and the pose-rate Jacobian included, as the closed loop does).
Prints the real-time ratio and per-100 Hz-tick wall-time percentiles.

Servo: heave and surge sinusoids of small amplitude (2 mm / 1 mm, so the slew limit never
binds) with position+velocity setpoints updated every physics step; amplitude ratio and phase of
the measured platform pose against the command, per frequency, with and without the velocity
setpoint (command blending off). Reports the -3 dB bandwidth (first frequency where the gain
drops below 1/sqrt(2)) and the phase lag at 1 Hz.
"""

from __future__ import annotations

import argparse
import os
import time

import mujoco
import numpy as np

from stewart_twin.platform.kinematics import leg_lengths, pose_rate_jacobian
from stewart_twin.platform.twin import StewartTwin


def bench_speed(seconds: float = 10.0) -> None:
    tw = StewartTwin()
    tw.reset()
    w = 2 * np.pi * 0.5
    amp = np.array([0.15, 0.1, 0.08, 0.08, 0.08, 0.1])
    n_sub = int(round(0.01 / tw.dt_s))
    ticks = []
    t_start = time.perf_counter()
    for k in range(int(seconds * 100)):
        t0 = time.perf_counter()
        t = k * 0.01
        pose = amp * np.sin(w * t)
        vel = amp * w * np.cos(w * t)
        tw.set_leg_commands(leg_lengths(pose), pose_rate_jacobian(pose) @ vel)
        tw.step(n_sub)
        ticks.append(time.perf_counter() - t0)
    wall = time.perf_counter() - t_start
    ticks_us = np.array(ticks) * 1e6
    p50, p90, p99 = np.percentile(ticks_us, [50, 90, 99])
    print(f"physics dt {tw.dt_s * 1e3:.1f} ms, commands at 100 Hz, {seconds:.0f} s simulated")
    print(f"real-time ratio: {seconds / wall:.1f}x  (wall {wall:.2f} s)")
    print(
        f"per 10 ms tick (10 physics steps + IK + read): p50 {p50:.0f} us, p90 {p90:.0f} us, "
        f"p99 {p99:.0f} us, max {ticks_us.max():.0f} us"
    )
    print(f"real-time ratio at the median tick: {1e4 / p50:.1f}x (robust to CPU contention)")
    # Physics alone, for reference: mj_step with the twin's own settings.
    m, d = tw.model, tw.data
    t0 = time.perf_counter()
    for _ in range(2000):
        mujoco.mj_step(m, d)
    print(f"bare mj_step: {(time.perf_counter() - t0) / 2000 * 1e6:.1f} us/step")
    try:
        print(f"load average (1 min): {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    except OSError:
        pass


def _response(tw: StewartTwin, axis: int, amp: float, f_hz: float, use_vel: bool):
    tw.reset()
    w = 2 * np.pi * f_hz
    cycles = max(4, int(np.ceil(2.0 * f_hz)))
    t_end = max(3.0, cycles / f_hz)
    n = int(round(t_end / tw.dt_s))
    ts, ys = [], []
    e = np.zeros(6)
    e[axis] = 1.0
    for _ in range(n):
        t = tw.data.time
        # Smooth onset (raised cosine over the first second) to avoid a transient.
        g = 0.5 - 0.5 * np.cos(np.pi * min(t, 1.0))
        gd = 0.5 * np.pi * np.sin(np.pi * t) if t < 1.0 else 0.0
        s = amp * g * np.sin(w * t)
        sd = amp * (gd * np.sin(w * t) + g * w * np.cos(w * t))
        pose = e * s
        tw.set_leg_commands(
            leg_lengths(pose), pose_rate_jacobian(pose) @ (e * sd) if use_vel else None
        )
        r = tw.step(1)
        ts.append(r.t_s)
        ys.append(r.pose[axis])
    ts, ys = np.array(ts), np.array(ys)
    keep = ts > t_end - (cycles - 1) / f_hz if t_end - (cycles - 1) / f_hz > 1.0 else ts > 1.0
    a = np.stack([np.sin(w * ts[keep]), np.cos(w * ts[keep]), np.ones(keep.sum())], axis=1)
    c = np.linalg.lstsq(a, ys[keep], rcond=None)[0]
    gain = np.hypot(c[0], c[1]) / amp
    phase_deg = np.degrees(np.arctan2(c[1], c[0]))
    return gain, phase_deg


def bench_servo() -> None:
    tw = StewartTwin(command_blend_s=0.0)  # setpoints every physics step: the servo alone
    freqs = [0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0, 15.0, 20.0]
    for axis, name, amp in ((2, "heave", 0.002), (0, "surge", 0.001)):
        for use_vel in (True, False):
            label = "pos+vel setpoint" if use_vel else "pos setpoint only"
            print(f"\n{name} ({label}), amplitude {amp * 1e3:.0f} mm:")
            print("  f_Hz   gain   phase_deg  lag_ms")
            bw = None
            for f in freqs:
                g, ph = _response(tw, axis, amp, f, use_vel)
                print(f"  {f:5.1f}  {g:5.3f}  {ph:8.2f}  {-ph / 360 / f * 1e3:6.2f}")
                if bw is None and g < 1 / np.sqrt(2):
                    bw = f
            print(f"  -3 dB bandwidth: {'> 20' if bw is None else f'< {bw:.0f}'} Hz")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated seconds (speed)")
    ap.add_argument("--servo", action="store_true", help="also measure the servo response")
    args = ap.parse_args()
    bench_speed(args.seconds)
    if args.servo:
        bench_servo()


if __name__ == "__main__":
    main()
