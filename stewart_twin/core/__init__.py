"""Foundations every other part may import: frames and units, limits, errors, constants, files."""
