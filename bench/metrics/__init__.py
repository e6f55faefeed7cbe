"""Metrics: pure, vectorised functions of arrays, grouped by kind, plus their registry entries.

Each function documents array shapes and units; a metric that must match a reference implementation names it
and is tested against it. ``bench.metrics.registry.metrics`` maps names to :class:`bench.metrics.base.Metric`.
"""
