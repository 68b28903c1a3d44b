"""Studies built on the closed loop: optimal bound, score minimum, tuning and the OMCT."""
