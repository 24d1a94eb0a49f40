"""Seeing what happened: static figures and Rerun recordings of a run's data.

:mod:`~omni_mj.viz.figures` draws the PNG figures (matplotlib, Agg);
:mod:`~omni_mj.viz.recording` writes the ``.rrd`` recording (3D playback and every time series)
and :mod:`~omni_mj.viz.recording_read` reads it back; :mod:`~omni_mj.viz.live` streams a run
to a viewer while it goes, with the same layout (:mod:`~omni_mj.viz.recording_layout`);
:mod:`~omni_mj.viz.artifacts` turns an experiment's ``[outputs]`` into the writers a run folder
gets, and opens the live stream. The recording modules import rerun; they are not imported here.
"""

from omni_mj.viz import artifacts, figures

__all__ = ["artifacts", "figures"]
