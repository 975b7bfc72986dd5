"""The independent plant: a discrete Cosserat rod (PyElastica) for synthetic experiments
and tests (optional dependency ``tendoscope[plant]``; see docs/plant.md). Nothing in the
physics layers imports this package.

- :class:`ElasticaPlant` (:mod:`tendoscope.plant.rod`): the rod built from a robot; statics
  (``relax``), dynamics (``advance``), tip, markers, geometric ``y_a``.
- :func:`record` (:mod:`tendoscope.plant.recordings`): a :class:`~tendoscope.experiment.recording.Recording`
  with the paper's sensor noise plus the noise-free truth; :func:`disk_guided` turns
  continuous tendons into disk-guided ones.
"""

from tendoscope.plant.recordings import DYNAMIC_ELEMENT_LENGTH, disk_guided, load_cell_error, record
from tendoscope.plant.rod import LAWS, ElasticaPlant

__all__ = ["DYNAMIC_ELEMENT_LENGTH", "LAWS", "ElasticaPlant", "disk_guided", "load_cell_error", "record"]
