"""Paper 000's improved DETR with CMAC curve tracking (section 2.2) for the tracking task.

Modules: :mod:`.backbone` (pre-convolution, Hourglass modules with intermediate supervision), :mod:`.encoder`
(cross-scale encoder, position encoding, deformable attention), :mod:`.losses` (Eq. 6 and the Hungarian set
loss), :mod:`.model` (the DETR and the RGB + pose dual-path fusion), :mod:`.cmac` (the CMAC) and
:mod:`.method` (the bench Method). Importing this package does not import torch.
"""

from bench.methods.detr_cmac.method import DETRCMAC, DETRCMACConfig

__all__ = ["DETRCMAC", "DETRCMACConfig"]
