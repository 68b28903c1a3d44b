"""Presentation: run folders, reports, rerun recordings and figures. Reads results only."""
