"""The bundled sweep specs (train and test populations), shipped as ``stewart_twin.sweeps``."""
