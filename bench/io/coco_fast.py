"""The fast path of the COCO keypoint readers: a typed decode of the file's bytes straight to arrays.

:func:`gt_columns` and :func:`result_columns` decode a ground-truth or results file with msgspec into typed
records whose ``keypoints`` stay raw JSON text; every keypoint list of the file is then read in one pass by
:mod:`bench.core.decimal_text` (correctly rounded, the same doubles orjson and ``json`` give). Keys the harness
does not use (``segmentation``, ``info``, ``licenses``, image sizes, ...) are checked as JSON and skipped, not
built into Python objects.

The fast path only ever *declines*: for any file it is not sure to read exactly as the dict path of
:mod:`bench.io.coco_json` would (non-ASCII bytes, a key of an unexpected type, a keypoint list that is not a flat
list of numbers, an integer literal too long to convert exactly, a non-finite number, several categories, ...)
it returns None, and the caller reads the file the ordinary way, which accepts the same files, gives the same
arrays and writes every error message. Columns it returns hold the same Python values orjson would have built
(integers as ints, other numbers as they were written), so the dict path's column checks run on them unchanged.
"""

from __future__ import annotations

import math
from typing import Any, Union

import msgspec
import numpy as np

from bench.core import decimal_text

__all__ = ["gt_columns", "result_columns", "number_lists"]

_Number = Union[int, float]


class _Image(msgspec.Struct):
    id: int


class _Annotation(msgspec.Struct):
    id: int
    image_id: int
    category_id: int
    keypoints: msgspec.Raw
    num_keypoints: int
    bbox: list[_Number]
    iscrowd: int
    area: _Number = math.nan


class _GroundTruth(msgspec.Struct):
    images: list[_Image]
    annotations: list[_Annotation]
    categories: list[Any]


class _Detection(msgspec.Struct):
    image_id: int
    category_id: int
    keypoints: msgspec.Raw
    score: _Number
    bbox: Union[list[_Number], None] = None
    segmentation: msgspec.Raw = msgspec.Raw(b"")


_GT_DECODER = msgspec.json.Decoder(_GroundTruth)
_RESULTS_DECODER = msgspec.json.Decoder(list[_Detection])

def number_lists(raws: list[msgspec.Raw], length: int) -> np.ndarray | None:
    """The raw JSON values ``raws`` (each already checked as JSON by msgspec) as float64 ``(len(raws), length)``,
    when every one is a flat list of exactly ``length`` finite numbers; None otherwise.

    The separators must be ``[``, ``length - 1`` commas and ``]`` for each value in turn, with nothing between
    one value's ``]`` and the next ``[``, so every other byte belongs to a token between two separators of one
    list; whitespace around a token is skipped (outside strings JSON allows it only between tokens, and a string
    is never a number). Tokens :func:`decimal_text.parse_tokens` leaves are read with ``float()`` when they
    have a dot or an exponent (then the double is the correctly rounded one either way); an integer literal left
    unread (over 16 digits) declines, since the dict path turns a list of integers into an integer array first,
    which a long one may overflow. ``-0`` is 0.0 as an integer (json's int 0), ``-0.0`` stays negative.
    """
    n = len(raws)
    if n == 0:
        return np.zeros((0, length))
    joined = b"".join(raws)
    buf = decimal_text.padded(joined)
    text = buf[decimal_text.PAD:decimal_text.PAD + len(joined)]
    sep = text == ord(",")
    sep |= text == ord("[")
    sep |= text == ord("]")
    pos = np.flatnonzero(sep)
    if len(pos) != n * (length + 1):
        return None
    rows = pos.reshape(n, length + 1)
    kinds = text[rows]
    if not ((kinds[:, 0] == ord("[")).all() and (kinds[:, -1] == ord("]")).all()
            and (kinds[:, 1:-1] == ord(",")).all()) or rows[0, 0] != 0 or rows[-1, -1] != len(text) - 1 \
            or (n > 1 and (rows[1:, 0] != rows[:-1, -1] + 1).any()):
        return None
    starts = (rows[:, :-1] + (1 + decimal_text.PAD)).ravel()
    ends = (rows[:, 1:] + decimal_text.PAD).ravel()
    space = text <= 32
    if space.any():
        spaces = n * (length - 1)
        if np.count_nonzero(space) == spaces and (text[rows[:, 1:-1] + 1] == ord(" ")).all():
            starts.reshape(n, length)[:, 1:] += 1      # json.dumps' ", " separators and no other whitespace
        else:
            _strip(buf, starts, ends)
    values, left = decimal_text.parse_tokens(buf, starts, ends)
    if len(left):
        raw = buf.data
        for i, a, b in zip(left.tolist(), starts[left].tolist(), ends[left].tolist()):
            token = raw[a:b].tobytes()
            if not any(c in token for c in b".eE"):
                return None
            try:
                v = float(token)
            except ValueError:
                return None
            if not math.isfinite(v):
                return None
            values[i] = v
    zeros = np.flatnonzero((values == 0) & np.signbit(values))
    for i in zeros.tolist():
        if buf[starts[i]:ends[i]].tobytes() == b"-0":
            values[i] = 0.0
    return values.reshape(n, length)


def _strip(buf: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> None:
    """Move each token's bounds past the whitespace around it (JSON allows it only between tokens; a token never
    runs past its separators, which are not whitespace)."""
    idx = np.flatnonzero(buf[starts] <= 32)
    while len(idx):
        starts[idx] += 1
        idx = idx[buf[starts[idx]] <= 32]
    idx = np.flatnonzero(buf[ends - 1] <= 32)
    while len(idx):
        ends[idx] -= 1
        idx = idx[buf[ends[idx] - 1] <= 32]


def _decode(decoder: msgspec.json.Decoder, raw: bytes) -> Any:
    if not raw.isascii():        # msgspec does not check the UTF-8 of skipped strings; the dict path does
        return None
    try:
        return decoder.decode(raw)
    except (msgspec.DecodeError, RecursionError):
        return None


def gt_columns(raw: bytes) -> dict[str, Any] | None:
    """A ground-truth file's bytes as ``category`` (the one category dict), ``image_ids`` and the annotation
    columns of ``bench.io.coco_json`` (``keypoints`` as float64 ``(N, 3K)``), or None (the dict path reads it)."""
    doc = _decode(_GT_DECODER, raw)
    if doc is None or len(doc.categories) != 1 or not isinstance(doc.categories[0], dict):
        return None
    cat = doc.categories[0]
    cat_id, names = cat.get("id"), cat.get("keypoints")
    if type(cat_id) is not int or not isinstance(names, list) or not names:
        return None
    anns = doc.annotations
    if any(a.category_id != cat_id for a in anns):
        return None
    kp = number_lists([a.keypoints for a in anns], 3 * len(names))
    if kp is None:
        return None
    return {"category": cat, "image_ids": [im.id for im in doc.images], "records": anns, "keypoints": kp,
            "id": [a.id for a in anns], "image_id": [a.image_id for a in anns],
            "num_keypoints": [a.num_keypoints for a in anns], "bbox": [a.bbox for a in anns],
            "iscrowd": [a.iscrowd for a in anns], "area": [a.area for a in anns]}


def result_columns(raw: bytes, category_id: int, num_joints: int) -> dict[str, Any] | None:
    """A results file's bytes as the detection columns of ``bench.io.coco_json`` for a GT of ``category_id`` with
    ``num_joints`` keypoints: ``image_id`` of every detection; ``keypoints`` float64 ``(M, 3K)``, ``score`` and
    ``bbox`` (None unless the first detection has one) of the ``M`` in that category; or None (the dict path
    reads it)."""
    dets = _decode(_RESULTS_DECODER, raw)
    if dets is None or any(len(d.segmentation) for d in dets):
        return None
    in_cat = [d.category_id == category_id for d in dets]
    keep = [d for d, c in zip(dets, in_cat) if c]
    kp = number_lists([d.keypoints for d in keep], 3 * num_joints)
    if kp is None:
        return None
    with_box = bool(dets) and dets[0].bbox not in (None, [])
    if with_box and any(d.bbox is None for d in keep):
        return None
    return {"image_id": [d.image_id for d in dets], "in_category": in_cat, "records": [None] * len(keep),
            "keypoints": kp, "score": [d.score for d in keep], "bbox": [d.bbox for d in keep] if with_box else None}
