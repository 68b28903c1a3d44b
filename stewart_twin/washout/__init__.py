"""Motion cueing (washout) algorithms sharing one step interface (:class:`Washout`)."""

from stewart_twin.washout.base import PoseCommand, Washout

__all__ = ["PoseCommand", "Washout"]
