"""Motion primitives for every class the papers name, as parametric functions of normalised phase.

One module per simulated dataset holds its classes' primitives and its :data:`MOTIONS` table
(:mod:`~bench.sim.motions.kard`, :mod:`~bench.sim.motions.cad60`, :mod:`~bench.sim.motions.service`,
:mod:`~bench.sim.motions.gestures`, :mod:`~bench.sim.motions.dance`, :mod:`~bench.sim.motions.dlsam`);
:mod:`~bench.sim.motions.primitives` has the :class:`Pose` they write, its angle conventions and the movements
several datasets share; :func:`generate` (:mod:`~bench.sim.motions.variation`) turns a spec into one take with
the variation a real performer brings. Several pairs are deliberately close, as in the real data: high arm wave /
two hand wave, drink / phone call, sit down / stand up (time-reversed), help / perform task (the same sweep at two
heights, paper 002), hello / call and coming / going (paper 003).
"""

from __future__ import annotations

from bench.sim.motions import cad60, dance, dlsam, gestures, kard, service
from bench.sim.motions.dlsam import DLSAM_CATEGORY
from bench.sim.motions.primitives import MotionSpec, Pose
from bench.sim.motions.variation import Motion, generate

__all__ = ["CLASSES", "MOTIONS", "DLSAM_CATEGORY", "MotionSpec", "Motion", "Pose", "generate"]

MOTIONS: dict[str, dict[str, MotionSpec]] = {
    name: {s.name: s for s in module.SPECS}
    for name, module in (("kard", kard), ("cad60", cad60), ("service", service), ("gestures", gestures),
                         ("dance", dance), ("dlsam", dlsam))
}
# Class names per dataset, in the dataset's own order (KARD a01..a18; paper 002's footnote order; ...).
CLASSES: dict[str, tuple[str, ...]] = {name: tuple(m) for name, m in MOTIONS.items()}
