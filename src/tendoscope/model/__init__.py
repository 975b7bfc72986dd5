"""The model layer: the robot description (:mod:`~tendoscope.model.robot`, robot files in
:mod:`~tendoscope.model.robotfile`), strain bases (:mod:`~tendoscope.model.basis`), Lie-group
kinematics (:mod:`~tendoscope.model.lie`), tendon transmissions
(:mod:`~tendoscope.model.disks` for disk-guided tendons) and the GVS Cosserat model
(:mod:`~tendoscope.model.gvs`) with its compiled kernels (``_kernels``).

It imports nothing from the simulation, estimation, experiment, plotting or CLI layers.
"""

from tendoscope.model.gvs import GVSModel, Loads, PointLoad

__all__ = ["GVSModel", "Loads", "PointLoad"]
