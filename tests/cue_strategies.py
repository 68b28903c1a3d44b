"""Hypothesis strategies for adversarial cue segments, shared by the safety tests.

A segment is ``(kind, arg, n_samples)``: ``step`` (specific-force offset from 1 g in m/s^2 and
body rates in rad/s, held), ``spike`` (each axis at -max, +max or 0), ``sine`` (frequency in
Hz, specific-force and rate amplitudes) and, optionally, ``bad`` (NaN, inf, a time step back or
a 1e6 value). Each test expands segments into cues its own way.
"""

from __future__ import annotations

import math

from hypothesis import strategies as st

from stewart_twin.core.frames import GRAVITY_MPS2 as G

F_MAX_MPS2 = 10.0 * G
"""Largest specific force the cue screening accepts (m/s^2)."""
W_MAX_RAD_S = math.radians(400.0)
"""Spike angular rate (rad/s)."""


def _vec(lo: float, hi: float) -> st.SearchStrategy:
    return st.lists(st.floats(lo, hi), min_size=3, max_size=3)


def cue_segments(
    spike_f_mps2: float, step_max_n: int, sine_max_n: int, bad: bool = False
) -> st.SearchStrategy:
    """One random cue segment.

    Parameters
    ----------
    spike_f_mps2 : float
        Magnitude of a spike's specific-force offset from 1 g (m/s^2).
    step_max_n, sine_max_n : int
        Longest step / sine segment (samples).
    bad : bool
        Also draw ``bad`` segments (non-finite, backwards time, huge values).
    """
    step = st.tuples(
        st.just("step"),
        st.tuples(_vec(-3 * G, 3 * G), _vec(-2.0, 2.0)),
        st.integers(5, step_max_n),
    )
    spike = st.tuples(
        st.just("spike"),
        st.tuples(
            st.lists(st.sampled_from([-spike_f_mps2, spike_f_mps2, 0.0]), min_size=3, max_size=3),
            st.lists(st.sampled_from([-W_MAX_RAD_S, W_MAX_RAD_S, 0.0]), min_size=3, max_size=3),
        ),
        st.integers(1, 3),
    )
    sine = st.tuples(
        st.just("sine"),
        st.tuples(st.floats(0.01, 20.0), _vec(-2 * G, 2 * G), _vec(-1.7, 1.7)),
        st.integers(10, sine_max_n),
    )
    if not bad:
        return st.one_of(step, spike, sine)
    worst = st.tuples(
        st.just("bad"), st.sampled_from(["nan", "inf", "back", "huge"]), st.integers(1, 30)
    )
    return st.one_of(step, spike, sine, worst)
