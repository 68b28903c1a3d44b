"""stewart-twin: a physics-validated digital twin of a flight-simulator motion base."""

__version__ = "0.1.0"
