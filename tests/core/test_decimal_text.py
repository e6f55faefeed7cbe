"""bench.core.decimal_text: plain decimals read in bulk are float()'s doubles bit for bit; the rest is left."""

from __future__ import annotations

import random
from decimal import Decimal

import numpy as np
import pytest

from bench.core import decimal_text
from bench.core.decimal_text import PAD, padded, parse_or_none, parse_tokens, stripped_length


def _parse(tokens: list[bytes]) -> tuple[np.ndarray, np.ndarray]:
    """``tokens`` joined by newlines, through parse_tokens."""
    text = b"\n".join(tokens) + b"\n"
    buf = padded(text)
    ends = np.flatnonzero(buf == ord("\n"))
    starts = np.empty_like(ends)
    starts[0] = PAD
    starts[1:] = ends[:-1] + 1
    return parse_tokens(buf, starts, ends)


def _bits(x: float) -> bytes:
    return np.float64(x).tobytes()


def _decimal(r: random.Random, digits: int) -> str:
    s = "".join(r.choice("0123456789") for _ in range(digits))
    if r.random() < 0.8:
        at = r.randint(0, digits)
        s = s[:at] + "." + s[at:]
    return ("-" if r.random() < 0.5 else "") + s


@pytest.mark.parametrize("longest", [8, 9, 12, 16])
def test_plain_decimals_are_floats_doubles(longest):
    """Every plain decimal of up to ``longest`` digits whose integer is below 2^53 is read, and is float()'s double
    bit for bit (-0.0 too); the chunks have only short tokens, up to 9 characters, or many longer ones."""
    r = random.Random(longest)
    tokens = [_decimal(r, r.randint(1, longest)) for _ in range(70_000)] + ["-0.000", "-0", "0.", ".0", "-.5"]
    values, left = _parse([t.encode() for t in tokens])
    exact = [int(t.lstrip("-").replace(".", "")) < 2 ** 53 and len(t.lstrip("-")) <= 16 for t in tokens]
    assert sorted(left.tolist()) == [i for i, ok in enumerate(exact) if not ok]
    for i, t in enumerate(tokens):
        if exact[i]:
            assert values[i].tobytes() == _bits(float(t)), t


def test_near_halfway_decimals_round_like_float():
    """The midpoint between two neighbouring doubles to 15 significant digits (with the last digit moved by one
    either way), and 2^53 - 1: where a parser that rounds more than once goes wrong."""
    r = random.Random(1)
    tokens = ["9007199254740991", "-9007199254740991", "4503599627370497.5"[:16]]
    for _ in range(3000):
        a = np.float64(r.uniform(1.0, 10.0) * 10.0 ** r.randint(0, 6))
        mid = (Decimal(float(a)) + Decimal(float(np.nextafter(a, np.inf)))) / 2
        ulp = Decimal(10) ** (mid.adjusted() - 14)
        tokens += [f"{m:.{14 - mid.adjusted()}f}" for m in (mid, mid + ulp, mid - ulp)]
    values, left = _parse([t.encode() for t in tokens])
    assert not len(left)
    assert all(values[i].tobytes() == _bits(float(t)) for i, t in enumerate(tokens))


@pytest.mark.parametrize("token", [b" 1", b"1 ", b"", b"-", b"+", b".", b"-.", b"1.2.3", b"1-2", b"--1", b"+-1",
                                   b"\xff1", b"1\x80", b"12345678901234567", b"9007199254740993", b"nan", b"inf",
                                   b"1_0", b"0x1", b"\xd9\xa1", b"1,5", b"..5", b"5..", b"1.2.", b"-1-",
                                   b"e5", b"1e", b"1e+", b"1e5.5", b"1e5e5", b"1e1234", b"1e23", b"1.5e-22",
                                   b"1e-23", b"1ee5", b"1e--5", b".e5"])
def test_anything_else_is_left_to_the_caller(token):
    for around in ([], [b"1.5"] * 5, [b"123456789.5"] * 40):     # alone; among short tokens; among long ones
        values, left = _parse(around + [token] + around)
        assert left.tolist() == [len(around)]
        assert np.array_equal(np.delete(values, left), [float(t) for t in around * 2])


def test_exponents_and_plus_signs_are_floats_doubles():
    """A decimal with an exponent (``e`` or ``E``, a sign, digits) is read where 10^exponent and 10^(exponent - q)
    are exact (at most 10^22 either way): one multiplication or division, float()'s double; a leading '+' too."""
    r = random.Random(5)
    tokens = ["+1", "+0.5", "-0e5", "1e22", "1E-22", "1e+05", "1.e5", ".5e1", "5.E-1", "123456789012345e7",
              "9.99999999999999e22", "-1.5e-7", "1e0000005"]
    for _ in range(30_000):
        mantissa = _decimal(r, r.randint(1, 15))
        exponent = r.randint(-25, 25)
        sign = r.choice(["", "+", "-"]) if exponent >= 0 else "-"
        plus = "+" if mantissa[0] != "-" and r.random() < 0.3 else ""
        tokens.append(f"{plus}{mantissa}{r.choice('eE')}{sign}{abs(exponent):0{r.randint(1, 3)}d}")
    values, left = _parse([t.encode() for t in tokens])
    for i in left.tolist():                          # only those that would take two roundings are left
        mantissa, _, exponent = tokens[i].replace("E", "e").partition("e")
        power, q = int(exponent), len(mantissa.partition(".")[2])
        assert i >= 13 and (abs(power) > 22 or abs(power - q) > 22), tokens[i]
    for i in sorted(set(range(len(tokens))) - set(left.tolist())):
        assert values[i].tobytes() == _bits(float(tokens[i])), tokens[i]


def test_parse_or_none_reads_the_rest_with_the_callers_rule():
    buf = padded(b"1.5 +2 3_0 abc inf")
    ends = np.array([PAD + 3, PAD + 6, PAD + 10, PAD + 14, PAD + 18])
    starts = np.array([PAD, PAD + 4, PAD + 7, PAD + 11, PAD + 15])
    assert parse_or_none(buf, starts[:3], ends[:3], float).tolist() == [1.5, 2.0, 30.0]
    assert parse_or_none(buf, starts[:4], ends[:4], float) is None                 # float refuses "abc"
    assert parse_or_none(buf, starts[4:], ends[4:], float) is None                 # not finite


@pytest.mark.parametrize("data", [b"", b"   ", b"abc", b"abc \n\t\r\x0b\x0c", b"x" + b" " * 300, b" " * 300 + b"x",
                                  b"1 2\n" * 100 + b"\n" * 255, b"1 2\n" + b"\n" * 257, b"\xa0", b"a\x00 "])
def test_stripped_length_is_that_of_rstrip(data):
    assert stripped_length(data) == len(data.rstrip())


def test_padded_puts_the_text_after_pad_bytes_in_whole_words():
    buf = padded(b"12,34")
    assert buf.dtype == np.uint8 and len(buf) % 8 == 0 and len(buf) >= PAD + 5 + 24
    assert buf[PAD:PAD + 5].tobytes() == b"12,34" and set(buf[:PAD].tolist()) == {ord("~")}


def test_scratch_is_per_thread():
    import threading

    seen = []
    t = threading.Thread(target=lambda: seen.append(decimal_text._scratch()))
    t.start()
    t.join()
    assert seen[0] is not decimal_text._scratch()
