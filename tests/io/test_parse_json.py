"""`safe_io.parse_json`: orjson for speed, with exactly `json.loads`'s values, acceptances and error messages."""

import json

import pytest

from bench.core import safe_io
from bench.core.errors import DatasetError


@pytest.mark.parametrize("text", [
    b'{"a": [1, 2.5, -0.0, 1e-320, 123456789012345678, "\\u00e9"], "b": {"c": null, "d": true}}',
    b'[0.1, 0.30000000000000004, 1.7976931348623157e308, 5e-324]',
    b'{"x": NaN, "y": Infinity, "z": -Infinity}',           # json writes these; orjson refuses them
    b'\xef\xbb\xbf{"bom": 1}',                               # a UTF-8 byte-order mark
    b'{"a": 1, "a": 2}',                                      # duplicate keys: the last wins in both
])
def test_values_are_json_loads_values(text, tmp_path):
    got = safe_io.parse_json(text, tmp_path / "f.json")
    want = json.loads(text.decode("utf-8-sig"))
    assert json.dumps(got, sort_keys=True) == json.dumps(want, sort_keys=True)
    assert type(got) is type(want)


@pytest.mark.parametrize("text, message", [
    (b'{"a": 1,,}', "invalid JSON: Expecting property name enclosed in double quotes (column 9)"),
    (b'{"a": [1, 2}\n', "invalid JSON: Expecting ',' delimiter (column 12)"),
    (b'[' * 100_000 + b']' * 100_000, "invalid JSON: nested too deeply to read"),
    (b'{"a": "\xff"}', "expected UTF-8 JSON, found byte 0xff at offset 7"),
])
def test_errors_are_the_json_path_errors(text, message, tmp_path):
    with pytest.raises(DatasetError, match=message.replace("(", r"\(").replace(")", r"\)")):
        safe_io.parse_json(text, tmp_path / "f.json", error=safe_io.file_error(DatasetError))


def test_nesting_json_reads_parses_whatever_orjsons_limit(tmp_path):
    text = b"[" * 900 + b"]" * 900
    assert safe_io.parse_json(text, tmp_path / "f.json") == json.loads(text)


def test_an_integer_beyond_64_bits_is_refused_by_the_reader_naming_the_field(tmp_path):
    """orjson reads it as a float (json as an int); the readers' type checks refuse it either way."""
    from bench.io.coco_json import load_coco_keypoints_gt

    assert safe_io.parse_json(b"[18446744073709551615, 123456789012345678901234567890]", tmp_path / "f.json") \
        == [18446744073709551615, 1.2345678901234568e+29]
    gt = tmp_path / "gt.json"
    gt.write_text('{"images": [{"id": 123456789012345678901234567890}], "annotations": [], '
                  '"categories": [{"id": 1, "keypoints": ["a"]}]}')
    with pytest.raises(DatasetError, match=r"image 0 \(id 1.2345678901234568e\+29\): id expected an integer"):
        load_coco_keypoints_gt(gt)
