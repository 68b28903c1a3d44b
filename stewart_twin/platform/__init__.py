"""The motion base: inverse/forward kinematics, the safety layer and the MuJoCo twin."""
