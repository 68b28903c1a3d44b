"""The MJCF twin (``scene.xml`` includes ``stewart.xml``), shipped as ``stewart_twin.models``."""
