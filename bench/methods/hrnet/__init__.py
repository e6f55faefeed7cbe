"""Paper 000's MC-HRNet-AM (section 2.1) and the HRNet-W32 reference, as top-down keypoints2d methods.

Modules: :mod:`.hrnet_w32` and :mod:`.mc_hrnet_am` (+ :mod:`.mc_blocks`) are the torch networks,
:mod:`.heatmaps` the numpy crops / targets / DARK decoding, :mod:`.train` the shared protocol and
:mod:`.method` the bench Methods. Importing this package does not import torch.
"""

from bench.methods.hrnet.method import HRNetW32Config, HRNetW32Method, MCHRNetAMConfig, MCHRNetAMMethod

__all__ = ["HRNetW32Config", "HRNetW32Method", "MCHRNetAMConfig", "MCHRNetAMMethod"]
