"""Aircraft cues: what the pilot would feel in the aircraft, from JSBSim flights or CSV files.

:mod:`~stewart_twin.cues.base` (the cue series and one sample), :mod:`~stewart_twin.cues.scenario`
(scenario TOML files), :mod:`~stewart_twin.cues.csv_source`, :mod:`~stewart_twin.cues.resample`,
and :mod:`stewart_twin.cues.aircraft` (JSBSim flight model, upset entry and recovery pilot).
"""

from stewart_twin.cues.base import AircraftCues, CueSample

__all__ = ["AircraftCues", "CueSample"]
