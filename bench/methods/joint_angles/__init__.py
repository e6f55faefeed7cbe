"""The joint-angle pipeline of paper 002 (section 3): hip and knee angles from a noisy RGB-D skeleton.

- ``angles-raw`` (:class:`AnglesRaw`): section 3.5, angles by vector algebra straight from the 3D joints, with
  the smallest of the three joints' confidences as the angle's confidence.
- ``angles-sparse`` (:class:`AnglesSparse`): section 3.6, sparse-coding denoising over a dictionary learnt
  from ground-truth angle windows (eqs. 3 and 4, lambda1 = 10, lambda2 = 0.001, K = 200).
- ``angles-ekf`` (:class:`AnglesEKF`): a constant-velocity Kalman filter and RTS smoother on the angle
  trajectories, the smoothing reference the denoiser is compared with.

``parts_to_3d`` is section 3.5's step from 2D part beliefs and depth to 3D parts. numpy only: importing this
package never imports torch.
"""

from bench.methods.joint_angles.ekf import AnglesEKF, AnglesEKFConfig
from bench.methods.joint_angles.lifting import parts_to_3d
from bench.methods.joint_angles.raw import AnglesRaw, AnglesRawConfig
from bench.methods.joint_angles.sparse import AnglesSparse, AnglesSparseConfig

__all__ = ["AnglesEKF", "AnglesEKFConfig", "AnglesRaw", "AnglesRawConfig", "AnglesSparse", "AnglesSparseConfig",
           "parts_to_3d"]
