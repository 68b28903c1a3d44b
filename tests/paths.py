"""Shared test constants."""

from pathlib import Path

REPO_ROOT: Path = Path(__file__).resolve().parents[1]
"""The checkout root (tests run from a checkout)."""
