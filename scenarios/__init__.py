"""The bundled scenario TOML files, shipped as ``stewart_twin.scenarios``."""
