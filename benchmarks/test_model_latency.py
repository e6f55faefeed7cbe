"""CPU latency of one forward pass (batch 1, one torch thread) of every vision model in its full (paper) config.

Run: ``.venv/bin/python -m pytest benchmarks/test_model_latency.py --benchmark-only -s`` (about 45 s on one
core; the full improved DETR alone is ~9 s a frame). Untrained weights: the forward pass costs the same.

- ``mc-hrnet-am``, ``hrnet-w32``: ``Config.full()`` (256x192 crop, paper 000 Table 1's networks) through the
  method's ``torch_model()`` on one crop of random pixels (heatmaps out).
- ``detr-cmac``: the improved DETR of :mod:`bench.methods.detr_cmac` in ``DETRCMACConfig.full()`` on one
  frame of its input size (640x480); linking and CMAC run offline and are not timed.
- ``blazepose``: MediaPipe's PoseLandmarker (IMAGE mode: person detector + landmark network) on one 256x256
  crop of the first person of the shipped COCO sample, through the method's ``latency_step``. MediaPipe runs
  its own (XNNPACK) threads; the torch pin does not apply to it.

Paper 000 gives no FPS, inference time or latency for any model; its only compute figures are GFLOPs and
parameter counts (Tables 1-2), printed beside ours for context. They are not comparable one to one.
"""

import pytest

from bench.methods.registry import methods as baselines
from bench.datasets.registry import datasets

# paper 000's compute figures (no timings exist in the paper): Table 1 GFLOPs / params, Table 2 GFLOPs
PAPER = {"mc-hrnet-am": "0.64 GFLOPs, 1.54 M params (Table 1); 0.65 GFLOPs (Table 2)",
         "hrnet-w32": "15.30 GFLOPs, 28.52 M params (Table 1); 5.15 GFLOPs (Table 2)"}
MEASURED: dict[str, tuple[float, str]] = {}    # name -> (median ms, what we ran)


@pytest.fixture(scope="module", autouse=True)
def report():
    torch = pytest.importorskip("torch")
    before = torch.get_num_threads()
    torch.set_num_threads(1)        # the latency protocol pins torch to one thread, as the run records do
    yield
    torch.set_num_threads(before)
    if MEASURED:
        print("\none forward pass, batch 1, CPU, 1 torch thread (median ms)   [paper 000: no FPS / inference time /"
              " latency reported for any model; its GFLOPs and params for context]")
        for name, (ms, what) in sorted(MEASURED.items()):
            paper = f"   [{PAPER[name]}]" if name in PAPER else "   [paper: none]"
            print(f"  {name:<12} {ms:10.2f} ms   {what}{paper}")


def _time(benchmark, perf, name: str, what: str, fn, rounds: int, warmup: int):
    """Median of ``rounds`` calls of ``fn`` after ``warmup``; returns ``fn``'s result."""
    benchmark.extra_info["what"] = f"{name}: {what}"
    if name in PAPER:
        benchmark.extra_info["paper"] = PAPER[name]
    out = benchmark.pedantic(fn, rounds=rounds, warmup_rounds=warmup, iterations=1)
    if benchmark.stats is not None:             # None under --benchmark-disable (one plain call)
        ms = benchmark.stats.stats.median * 1000.0
        MEASURED[name] = (ms, what)
        perf.figure(f"vision.{name}", ms, unit="ms", better="lower", floor=None, section="vision",
                    what=f"`{name}`: {what}, median of {rounds}",
                    reference=f"paper 000: no timing ({PAPER[name]})" if name in PAPER else "paper: no timing")
    return out


def _forward(method: str):
    """(zero-arg forward at batch 1, input shape, params in millions) of ``method``'s full config, untrained."""
    import torch

    cls = baselines.get(method)
    torch.manual_seed(0)
    net, shape = cls(cls.Config.full()).torch_model()
    net.eval()
    x = torch.rand(shape)
    params = sum(p.numel() for p in net.parameters()) / 1e6

    def step():
        with torch.no_grad():
            return net(x)

    return step, tuple(shape), params


@pytest.mark.parametrize("method, rounds, warmup", [("mc-hrnet-am", 20, 2), ("hrnet-w32", 10, 1),
                                                    ("detr-cmac", 3, 0)])   # the full DETR: ~9 s a forward
def test_full_model_forward(benchmark, perf, method, rounds, warmup):
    step, shape, params = _forward(method)
    what = f"full config, input {shape[2]}x{shape[3]} px (h x w), {params:.2f} M params (ours)"
    assert _time(benchmark, perf, method, what, step, rounds, warmup) is not None


def test_blazepose_landmarker(benchmark, perf):
    pytest.importorskip("mediapipe")
    import numpy as np

    from bench.methods.blazepose import BlazePose
    from bench.core.errors import ConfigError

    model = BlazePose()
    try:
        model.config.resolved_model_path()
    except ConfigError as exc:
        pytest.skip(str(exc))
    step = model.latency_step(datasets.get("coco")().episodes()[0])   # first frame, first person box
    joints, _ = step()
    assert np.isfinite(joints[:, :2]).any(), "no pose found in the sample crop: we would time the detector alone"
    crop = model.config.crop_size
    _time(benchmark, perf, "blazepose", f"MediaPipe PoseLandmarker full, IMAGE mode, one {crop}x{crop} crop", step,
          30, 3)
