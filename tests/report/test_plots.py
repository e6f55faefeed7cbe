"""Plots readable at a glance: legends beside the data (never over it), a distinct colour and marker for each of
up to 16 series, and every axis labelled with its unit. Each plot kind is drawn with 16 methods and its legend's
box is checked against every panel's box."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from bench.report import plots

METHODS = [f"method-{i:02d}" for i in range(16)]


@pytest.fixture
def drawn(monkeypatch):
    """The figures the plotters hand to ``save_png``, drawn (so text and legend boxes are laid out)."""
    figures = []
    real = plots.save_png

    def keep(fig, path):
        fig.canvas.draw()
        figures.append(fig)
        return path

    monkeypatch.setattr(plots, "save_png", keep)
    yield figures
    plots.save_png = real
    import matplotlib.pyplot as plt

    plt.close("all")


def _rows():
    rows = []
    for i, m in enumerate(METHODS):
        for ms in (100, 400):
            v = 0.05 + 0.002 * i + ms / 1e4
            rows.append({"method": m, "metric": f"mpjpe@{ms}ms", "value": v, "ci_low": v - 0.004, "ci_high": v + 0.004,
                         "unit": "m", "latency_p50_ms": 0.1 * (i + 1)})
    return pd.DataFrame(rows)


def _extras():
    eps = list(np.linspace(0, 1, 11))
    angles = [("m", {"epsilons": eps, "rmse_vs_epsilon": {"mean": [5.0 + k for k in range(11)]},
                     "detection_rate_vs_epsilon": {"mean": [1.0 - 0.05 * k for k in range(11)]}})]
    tracks = [(m, {"action_accuracy": {"jump": 0.5, "spin": 0.6, "thomas_total_spin": 0.4}}) for m in METHODS]
    return [(m, e) for m in METHODS for _, e in angles], tracks


def _check(fig):
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None] + list(fig.legends)
    assert len(legends) == 1, "one legend per figure"
    box = legends[0].get_window_extent()
    for ax in fig.axes:
        if ax.get_label() == "<colorbar>":
            continue
        assert not box.overlaps(ax.get_window_extent()), f"legend over the panel {ax.get_title()!r}"
        assert ax.get_xlabel() and ax.get_ylabel() and "(" in ax.get_ylabel(), "every axis labelled with its unit"
    handles = legends[0].legend_handles
    styles = set()
    for h in handles:
        line = h.lines[0] if hasattr(h, "lines") and not hasattr(h, "get_color") else h
        colour = tuple(np.round(np.asarray(line.get_color() if hasattr(line, "get_color") else line.get_facecolor(),
                                           dtype=float).ravel()[:3], 3))
        marker = line.get_marker() if hasattr(line, "get_marker") else ""
        styles.add((colour, marker))
    assert len(styles) == len(handles) == 16, "a distinct colour and marker for each of 16 series"


def test_every_plot_kind_keeps_its_legend_off_the_data(drawn, tmp_path):
    df = _rows()
    angles, tracks = _extras()
    assert plots.mpjpe_vs_delay(df, "fusion on x", tmp_path / "a.png")
    assert plots.primary_vs_latency(df[df.metric == "mpjpe@100ms"], "fusion on x", tmp_path / "b.png", "mpjpe@100ms")
    assert plots.rmse_vs_epsilon(angles, "joint-angles on x", tmp_path / "c.png")
    assert plots.accuracy_per_action(tracks, "tracking on x", tmp_path / "d.png")
    assert len(drawn) == 4
    for fig in drawn:
        _check(fig)


def test_series_styles_are_distinct_and_stable():
    a = plots.series_styles(METHODS)
    assert len({(tuple(s["color"]), s["marker"]) for s in a.values()}) == 16
    assert len({tuple(s["color"]) for s in a.values()}) == 16                  # colour alone separates 16
    assert plots.series_styles(METHODS) == a


def test_the_sensor_sweep_plot_has_one_legend_beside_its_panels(drawn, tmp_path):
    """`bench sweep-sensors`' figure: one panel per delay, one legend for all of them, over no panel."""
    from bench.datasets.registry import datasets
    from bench.methods.ekf import EKF
    from bench.methods.ekf_ca import EKFCA
    from bench.methods.hold_last import HoldLast
    from bench.report.fusion_sensors import plot, sweep_sensors

    episodes = datasets.get("aistpp")().episodes()
    result = sweep_sensors(episodes, [HoldLast, EKF, EKFCA], dataset="aistpp", dataset_revision="r",
                           noise=(0.01, 0.05), drift=(0.0, 0.02), seeds=(0,))
    assert plot(result, tmp_path / "sweep.png")
    (fig,) = drawn
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    assert len(legends) == 1 and len(fig.axes) == 2
    box = legends[0].get_window_extent()
    assert not any(box.overlaps(ax.get_window_extent()) for ax in fig.axes)
    colours = {tuple(np.round(h.get_color(), 3)) if not isinstance(h.get_color(), str) else h.get_color()
               for h in legends[0].legend_handles}
    assert len(colours) == 3                                       # one colour per method; line style: drift
    assert all("(cm" in ax.get_xlabel() and "(cm)" in ax.get_ylabel() for ax in fig.axes)
