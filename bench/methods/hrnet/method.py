"""``mc-hrnet-am`` and ``hrnet-w32``: top-down 2D keypoint methods on ground-truth person boxes (task keypoints2d).

Both share HRNet's protocol (:mod:`.train`): box crop + affine warp to the input size, Gaussian heatmaps at
input / 4, target-weighted MSE, Adam, flip-free testing with DARK sub-pixel decoding. They differ in the
network: :mod:`.hrnet_w32` (Sun et al. 2019) or paper 000's MC-HRNet-AM (:mod:`.mc_hrnet_am`, section 2.1).
The paper states no training schedule; its HRNet-W32 comparison implies HRNet's, which :meth:`full` uses.

The default configs are small (input 64x48, one narrow module per stage, 300 steps at batch 16: 30-100 s on
two shared CPU cores, see the report in tests/methods/test_hrnet.py); ``Config.full()`` is the paper's size (256x192 input, HRNet-W32 / the Lite-HRNet-30-sized MC-HRNet-AM,
210 epochs at batch 32). torch is imported inside the methods only.

    from bench.methods.hrnet import MCHRNetAMMethod
    m = MCHRNetAMMethod(seed=0); m.fit(train_episodes, "keypoints2d"); preds = m.predict(test_episodes)
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from bench.core.cache import fit_path
from bench.core.files import atomic_write_bytes
from bench.methods.common import fit_cached, load_checkpoint, torch_bytes
from bench.methods.base import Method, config_from_dict, config_hash
from bench.methods.hrnet import train as T
from bench.core.errors import ConfigError, MethodError
from bench.geometry.skeletons import trained_to_layout
from bench.core.types import Episode, Prediction

__all__ = ["HRNetW32Config", "HRNetW32Method", "MCHRNetAMConfig", "MCHRNetAMMethod"]

TASK = "keypoints2d"


def _check_int(cls: str, name: str, v: Any, low: int) -> None:
    if not (isinstance(v, int) and not isinstance(v, bool) and v >= low):
        raise ConfigError(f"{cls}.{name} must be an int >= {low}, got {v!r}")


@dataclass(frozen=True, slots=True)
class _TopDownConfig:
    """Protocol fields shared by both networks (HRNet's w32_256x192_adam_lr1e-3 setting in :meth:`full`)."""

    input_height: int = 64             # crop height in pixels (paper: 256)
    input_width: int = 48              # crop width in pixels (paper: 192); heatmaps are input / 4
    joints: int = 17                   # heatmaps (COCO-17)
    sigma: float = 1.5                 # Gaussian σ of the targets in heatmap pixels (HRNet: 2 at 64x48)
    box_padding: float = 1.25          # the box is grown to the input aspect, then by this factor (HRNet)
    steps: int = 300                   # optimizer steps (used when epochs == 0)
    epochs: int = 0                    # > 0: train this many passes over the crops instead (paper/HRNet: 210)
    batch_size: int = 16               # HRNet: 32 per GPU
    lr: float = 4e-3                   # Adam (HRNet: 1e-3; the 300-step run learns faster at 4e-3)
    lr_drops: tuple[float, ...] = (170 / 210, 200 / 210)   # fractions of training where lr x 0.1 (HRNet)
    scale_aug: float = 0.15            # random scale ± this fraction (HRNet: 0.35)
    rotation_aug: float = 0.0          # random rotation scale in degrees, applied with probability 0.6 (HRNet: 45)
    flip_aug: bool = True              # random horizontal flip with left/right swap while training
    max_train_crops: int = 1500        # training persons kept (evenly spaced); 0 keeps all
    dark: bool = True                  # DARK sub-pixel decoding (False: HRNet's quarter-pixel shift)
    threads: int = 1                   # torch intra-op threads (fixed, so outputs do not depend on the machine)

    def __post_init__(self) -> None:
        cls = type(self).__name__
        for f in fields(self):               # JSON gives lists where the config holds tuples
            if isinstance(getattr(self, f.name), list):
                object.__setattr__(self, f.name, tuple(getattr(self, f.name)))
        for name, low in (("input_height", 32), ("input_width", 32), ("joints", 1), ("steps", 1), ("epochs", 0),
                          ("batch_size", 2), ("max_train_crops", 0), ("threads", 1)):
            _check_int(cls, name, getattr(self, name), low)
        if self.input_height % 16 or self.input_width % 16:
            raise ConfigError(f"{cls}: input size must be a multiple of 16 (heatmaps at input / 4, three more "
                              f"halvings), got {self.input_height}x{self.input_width}")
        for name in ("sigma", "lr", "box_padding"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise ConfigError(f"{cls}.{name} must be a positive number, got {v!r}")
        if not (0 <= self.scale_aug < 1):
            raise ConfigError(f"{cls}.scale_aug must be in [0, 1), got {self.scale_aug!r}")
        if not (0 <= self.rotation_aug <= 90):
            raise ConfigError(f"{cls}.rotation_aug must be in [0, 90] degrees, got {self.rotation_aug!r}")
        if not all(isinstance(f, (int, float)) and 0 < f < 1 for f in self.lr_drops):
            raise ConfigError(f"{cls}.lr_drops must be fractions in (0, 1), got {self.lr_drops!r}")
        for name in ("flip_aug", "dark"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{cls}.{name} must be true or false, got {getattr(self, name)!r}")


_FULL_PROTOCOL = dict(input_height=256, input_width=192, sigma=2.0, epochs=210, batch_size=32, lr=1e-3,
                      scale_aug=0.35, rotation_aug=45.0, max_train_crops=0)


# The zoo's training run, the same for both networks (one budget: steps x batch): the small networks at twice
# the cells' input (128x96, heatmaps 32x24, σ 2 as HRNet's 64x48 heatmaps), trained on every training person
# (no subsampling) for 17x the steps a cell takes, lr dropped x0.1 at 170 and 200 of 210 epochs' worth of steps.
# At 1,500 steps this input gave OKS AP 0.47 / 0.54 on the dance-sim test videos, against 0.41 for 3,000 steps at
# 64x48: resolution, not steps, held the cell-sized models back.
ZOO_PROTOCOL = dict(input_height=128, input_width=96, sigma=2.0, steps=5000, batch_size=16, lr=2e-3,
                    max_train_crops=0)


@dataclass(frozen=True, slots=True)
class HRNetW32Config(_TopDownConfig):
    width: int = 8                             # C of the highest-resolution branch (W32: 32)
    stem: int = 16                             # stem / stage-1 planes (64)
    stage1_blocks: int = 1                     # Bottlenecks in stage 1 (4)
    modules: tuple[int, int, int] = (1, 1, 1)  # modules in stages 2-4 (1, 4, 3)
    blocks: int = 1                            # BasicBlocks per branch per module (4)

    def __post_init__(self) -> None:
        _TopDownConfig.__post_init__(self)
        for name in ("width", "stem", "stage1_blocks", "blocks"):
            _check_int("HRNetW32Config", name, getattr(self, name), 1)
        if len(self.modules) != 3 or any(not isinstance(m, int) or m < 1 for m in self.modules):
            raise ConfigError(f"HRNetW32Config.modules must be three ints >= 1, got {self.modules!r}")

    @classmethod
    def zoo(cls, **overrides: Any) -> "HRNetW32Config":
        """The model-zoo training run (``bench train hrnet-w32 dance-sim``): see :data:`ZOO_PROTOCOL`; width 16
        (as MC-HRNet-AM's small config) instead of the cells' 8."""
        return replace(cls(width=16, **ZOO_PROTOCOL), **overrides)

    @classmethod
    def full(cls, **overrides: Any) -> "HRNetW32Config":
        """HRNet-W32 at 256x192 with HRNet's training schedule."""
        return replace(cls(width=32, stem=64, stage1_blocks=4, modules=(1, 4, 3), blocks=4, **_FULL_PROTOCOL),
                       **overrides)


@dataclass(frozen=True, slots=True)
class MCHRNetAMConfig(_TopDownConfig):
    stem: int = 16                             # stage-1 channels (full: 32)
    width: int = 16                            # highest-resolution branch (full: 40)
    modules: tuple[int, int, int] = (1, 1, 1)  # modules in stages 2-4 (full: 3, 8, 3)
    blocks: int = 1                            # MC blocks per module (full: 2)
    kernels: int = 4                           # parallel dynamic-convolution kernels (Eq. 3: n)
    coordinate_attention: bool = True          # stage-3 coordinate attention (the "AM")

    def __post_init__(self) -> None:
        _TopDownConfig.__post_init__(self)
        for name in ("stem", "width", "blocks", "kernels"):
            _check_int("MCHRNetAMConfig", name, getattr(self, name), 1)
        if self.width % 2 or self.stem % 2:
            raise ConfigError(f"MCHRNetAMConfig: stem and width must be even (blocks split channels in halves), "
                              f"got stem={self.stem}, width={self.width}")
        if len(self.modules) != 3 or any(not isinstance(m, int) or m < 1 for m in self.modules):
            raise ConfigError(f"MCHRNetAMConfig.modules must be three ints >= 1, got {self.modules!r}")
        if not isinstance(self.coordinate_attention, bool):
            raise ConfigError(f"MCHRNetAMConfig.coordinate_attention must be true or false, "
                              f"got {self.coordinate_attention!r}")

    @classmethod
    def zoo(cls, **overrides: Any) -> "MCHRNetAMConfig":
        """The model-zoo training run (``bench train mc-hrnet-am dance-sim``): see :data:`ZOO_PROTOCOL`."""
        return replace(cls(**ZOO_PROTOCOL), **overrides)

    @classmethod
    def full(cls, **overrides: Any) -> "MCHRNetAMConfig":
        """The paper-sized MC-HRNet-AM at 256x192 with HRNet's training schedule."""
        return replace(cls(stem=32, width=40, modules=(3, 8, 3), blocks=2, **_FULL_PROTOCOL), **overrides)


class _TopDownHeatmapMethod(Method):
    """Shared fit / predict / cache of the two heatmap networks; subclasses build the network."""

    tasks = (TASK,)
    exact_numerics = False   # trained by SGD
    seeded = True            # the seed sets its random initialisation and sampling

    def __init__(self, config: Any = None, *, seed: int = 0):
        super().__init__(config, seed=seed)
        self.use_cache = True          # read/write the checkpoint cache
        self.loaded_from_cache = False
        self.losses: list[float] = []  # training loss of every step
        self._net: Any = None
        self._layout = "coco17"        # the joint layout the heatmaps were trained on

    def _build(self) -> Any:
        raise NotImplementedError

    def _check_train(self, train: Sequence[Episode], task: str) -> None:
        if task != TASK:
            raise ConfigError(f"{self.name} supports task {TASK!r}, got {task!r}")
        if not train:
            raise MethodError(f"{self.name}: fit needs at least one training episode")
        bad = [ep.id for ep in train if ep.skeleton.num_joints != self.config.joints]
        if bad:
            raise MethodError(f"{self.name}: expected {self.config.joints}-joint episodes (coco17), got "
                              f"{train[0].skeleton.num_joints} joints in {bad[:3]}")
        layouts = {ep.skeleton.name for ep in train}
        if len(layouts) > 1:
            raise MethodError(f"{self.name}: training episodes mix joint layouts {sorted(layouts)}")

    def fit(self, train: Sequence[Episode], task: str) -> None:
        self._check_train(train, task)
        path = fit_path(self.name, config_hash(self), T.training_fingerprint(train), self.seed)
        self.loaded_from_cache = fit_cached(self, path, lambda: self._train(train))

    def training(self, train: Sequence[Episode], task: str, device: str = "cpu") -> T.HeatmapTraining:
        """The whole of ``fit``'s training as resumable steps (``bench train``); ``finish()`` installs the net."""
        import torch

        self._check_train(train, task)
        self._layout = train[0].skeleton.name
        cfg = self.config
        samples = T.collect_samples(train, (cfg.input_width, cfg.input_height), cfg.box_padding,
                                    cfg.max_train_crops)

        def install(net: Any, losses: list[float]) -> None:
            self._net, self.losses = net, losses

        with T.torch_context(cfg.threads):
            torch.manual_seed(self.seed)
            net = self._build()
            return T.HeatmapTraining(net, samples, cfg, self.seed, device, on_finish=install)

    def _train(self, train: Sequence[Episode]) -> None:
        run = self.training(train, TASK)
        with run.context():
            while run.done < run.total_steps:
                run.step()
        run.finish()

    def _require_net(self) -> None:
        if self._net is None:
            raise MethodError(f"{self.name}: predict called before fit (or load)")

    def predict(self, episodes: Sequence[Episode]) -> list[Prediction]:
        """``joints2d (T, P, J, 3)``: x, y pixels and the heatmap peak; ``scores (T, P)`` for every GT box.

        Episodes of another layout than the training one (a model trained on COCO-17 dance tested on MPII)
        get the trained joints through the layout's map to COCO-17; joints it has no counterpart for are NaN
        with score 0, so they count as missed."""
        self._require_net()
        out = []
        with T.torch_context(self.config.threads):
            for ep in episodes:
                j2d, scores = T.predict_episode(self._net, ep, self.config)
                j2d = trained_to_layout(j2d, self._layout, ep.skeleton, method=self.name, where=f"episode {ep.id!r}")
                out.append(Prediction(episode_id=ep.id, joints2d=j2d, scores=scores))
        return out

    def latency_step(self, episode: Episode):
        """One person crop's forward pass at batch 1 (the crop is prepared outside the timed call)."""
        import torch

        self._require_net()
        cfg = self.config
        x = torch.zeros(1, 3, cfg.input_height, cfg.input_width)
        if episode.frames is not None and episode.boxes is not None:
            from bench.methods.hrnet.heatmaps import box_center_size, crop_affine, warp
            from bench.datasets.frames import iter_frames

            img = next(iter_frames(episode.frames))
            box = next((b for b in episode.boxes[0] if T._valid_box(b)), None)
            if box is not None:
                c, s = box_center_size(box, cfg.input_width / cfg.input_height, cfg.box_padding)
                crop = warp(img, crop_affine(c, s, (cfg.input_width, cfg.input_height)),
                            (cfg.input_width, cfg.input_height))
                x = torch.from_numpy(T.to_input(crop[None]))
        net = self._net

        def step():
            with torch.no_grad():
                return net(x)

        return step

    def torch_model(self):
        net = self._net if self._net is not None else self._build().eval()
        return net, (1, 3, self.config.input_height, self.config.input_width)

    def paper_model(self):
        """The full config (paper 000 Table 1's network) at 256x192, untrained: its params and FLOPs."""
        full = type(self)(self.Config.full(joints=self.config.joints), seed=self.seed)
        return full._build().eval(), (1, 3, full.config.input_height, full.config.input_width)

    def checkpoint_bytes(self) -> bytes:
        """What :meth:`save` writes (and the checkpoint cache holds)."""
        if self._net is None:
            raise MethodError(f"{self.name}: nothing to save before fit")
        return torch_bytes({"config": self.config_dict(), "seed": self.seed, "version": self.version,
                            "losses": list(self.losses), "state": self._net.state_dict(), "layout": self._layout})

    def save(self, path: Path) -> None:
        atomic_write_bytes(Path(path), self.checkpoint_bytes())

    def load(self, path: Path) -> None:
        blob = load_checkpoint(path, self.name, self.version)
        self.config = config_from_dict(self.Config, blob["config"])
        self.seed = int(blob["seed"])
        self.losses = [float(v) for v in blob["losses"]]
        self._layout = str(blob.get("layout", "coco17"))
        net = self._build()
        net.load_state_dict(blob["state"])
        self._net = net.eval()


class HRNetW32Method(_TopDownHeatmapMethod):
    """HRNet-W32 (Sun et al. 2019), the standard reference of paper 000's Table 1."""

    name = "hrnet-w32"
    version = "1"
    Config = HRNetW32Config

    def _build(self):
        from bench.methods.hrnet.hrnet_w32 import HRNet, HRNetSpec

        c = self.config
        return HRNet(HRNetSpec(width=c.width, stem=c.stem, stage1_blocks=c.stage1_blocks, modules=tuple(c.modules),
                               blocks=c.blocks, joints=c.joints))


class MCHRNetAMMethod(_TopDownHeatmapMethod):
    """Paper 000's MC-HRNet-AM (section 2.1)."""

    name = "mc-hrnet-am"
    version = "1"
    Config = MCHRNetAMConfig

    def _build(self):
        from bench.methods.hrnet.mc_hrnet_am import MCHRNetAM, MCSpec

        c = self.config
        return MCHRNetAM(MCSpec(stem=c.stem, width=c.width, modules=tuple(c.modules), blocks=c.blocks,
                                kernels=c.kernels, coordinate_attention=c.coordinate_attention, joints=c.joints))
