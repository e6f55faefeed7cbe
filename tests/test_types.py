import dataclasses

import numpy as np
import pytest

from bench.core.errors import ConfigError
from bench.geometry.skeletons import BLAZEPOSE33, COCO17, LAYOUTS, MPII16, convert
from bench.core.types import Episode, Skeleton


def test_core_types_are_frozen():
    ep = Episode(id="a", dataset="x", subject="s", fps=30.0, skeleton=COCO17, joints3d=np.zeros((2, 17, 3)))
    with pytest.raises(dataclasses.FrozenInstanceError):
        ep.id = "b"  # type: ignore[misc]
    assert ep.num_frames == 2


def test_coco17_layout_matches_pycocotools_constants():
    assert COCO17.num_joints == 17
    assert COCO17.sigmas[0] == pytest.approx(0.026) and COCO17.sigmas[-1] == pytest.approx(0.089)
    assert (5, 6) in COCO17.flip_pairs and (15, 16) in COCO17.flip_pairs
    assert (15, 13) in COCO17.edges  # COCO's 1-based (16, 14)


@pytest.mark.parametrize("name", sorted(LAYOUTS))
def test_every_layout_maps_to_coco17(name):
    sk = LAYOUTS[name]
    idx = sk.maps["coco17"]
    assert len(idx) == 17
    assert all(-1 <= i < sk.num_joints for i in idx)
    for k, i in enumerate(idx):
        if i >= 0 and k >= 5:  # limbs keep their side
            side = COCO17.joints[k].split("_")[0]
            assert sk.joints[i].lower().startswith(side[0]), (k, sk.joints[i])


def test_convert_fills_missing_with_nan():
    pts = np.arange(16 * 2, dtype=float).reshape(1, 16, 2)
    out = convert(pts, MPII16, "coco17")
    assert out.shape == (1, 17, 2)
    assert np.isnan(out[0, :5]).all()
    np.testing.assert_array_equal(out[0, 16], pts[0, 0])  # right ankle
    bp = np.random.default_rng(0).normal(size=(3, 33, 3))
    np.testing.assert_array_equal(convert(bp, BLAZEPOSE33, "coco17")[:, 0], bp[:, 0])
    with pytest.raises(ConfigError, match="expected 16 joints"):
        convert(np.zeros((1, 15, 2)), MPII16, "coco17")


def test_skeleton_validation():
    with pytest.raises(ValueError, match="unique"):
        Skeleton("bad", ("a", "a"))
    with pytest.raises(ValueError, match="outside"):
        Skeleton("bad", ("a", "b"), edges=((0, 2),))
