"""Live mode: the twin beside a running flight simulator (UDP cues in, legs out, in real time)."""
