"""Decimal numbers of a text file parsed in bulk with numpy, correctly rounded.

:func:`parse_tokens` reads the tokens ``buf[starts[i]:ends[i]]`` of a buffer made by :func:`padded` as float64. A
token that is a sign (optional) and then digits with at most one ``.`` (at least one digit, 16 characters at most
after the sign) is the integer M of its digits over 10^q, q the digits after the dot. With M < 2^53 both are exact
in float64 (q <= 15), so the one IEEE division M / 10^q is the correctly rounded value of the decimal: the double
``float()`` and ``np.loadtxt`` give, bit for bit (``-0.0`` included). With an exponent after it (``1.5e-05``) the
value is M times or over an exact power of ten, where there is one (10^22 at most), again one rounding. Every
other token (spaces, more digits, larger exponents, junk) comes back by index for the caller to read with
``float()`` or to refuse (:func:`parse_or_none`): what a file may hold is the caller's rule, not this module's.

How: a token's last 8 bytes are loaded as one little-endian uint64 (two aligned loads and shifts). Bytes before the
token are masked off, ``'0'..'9'`` become 0..9 and every other byte is flagged; one flagged byte may be the dot,
found by a popcount of the flags. The digits in front of the dot move up over it and three multiply-shift steps
add the 8 digit bytes into an integer (SWAR). Where a chunk holds longer tokens, their ninth character, or the 8
characters in front of the last 8, are read the same way; tokens with an exponent, split at its ``e``, are read as
two such tokens. The work goes in chunks through scratch arrays kept per thread: fresh temporaries of that size
come from the allocator as new pages each time, which costs more than the arithmetic.
"""

from __future__ import annotations

import math
import threading
from types import SimpleNamespace
from typing import Callable

import numpy as np

__all__ = ["PAD", "stripped_length", "padded", "padded_lines", "token_starts", "parse_tokens", "parse_or_none"]

PAD = 16                      # bytes before the text in a padded buffer (a window reaches 16 back from a token's end)
_CHUNK = 1 << 15              # tokens a step: each scratch array is 256 KiB
_FEW = 256                    # tokens: so many not plain decimals are left to the caller's float() as they are

_U = np.uint64
_BYTES = 0x0101010101010101
_X20, _X30, _X65 = _U(0x20 * _BYTES), _U(0x30 * _BYTES), _U(0x65 * _BYTES)
_X7F, _X76, _X80 = _U(0x7F * _BYTES), _U(0x76 * _BYTES), _U(0x80 * _BYTES)
_ONES = _U((1 << 64) - 1)
_SWAR = ((_U(10 * (1 << 8) + 1), _U(8), _U(0x00FF00FF00FF00FF)),      # 8 digits -> 4 pairs -> 2 quads -> 1
         (_U(100 * (1 << 16) + 1), _U(16), _U(0x0000FFFF0000FFFF)),
         (_U(10000 * (1 << 32) + 1), _U(32), None))
_EXACT = _U(1 << 53)
_TEN7 = _U(10 ** 7)
_POW10 = np.array([10 ** k for k in range(9)], dtype=np.uint64)
_TENS = np.array([10.0 ** k for k in range(23)])       # exact
# Indexed by popcount(flags - 1): 8j + 7 for one flagged byte j, 64 for none, anything else for two or more.
_TAIL = np.full(130, np.nan)          # 10^q for a dot in the last 8 characters; from 65 on negated (a '-')
_HEAD = np.full(65, np.nan)           # 10^q for a dot in the 8 characters in front of those
for _j in range(8):
    _TAIL[8 * _j + 7] = 10.0 ** (7 - _j)
    _HEAD[8 * _j + 7] = 10.0 ** (15 - _j)
_TAIL[64] = _HEAD[64] = 1.0
_TAIL[65:] = -_TAIL[:65]
_local = threading.local()


def stripped_length(data: bytes) -> int:
    """``len(data.rstrip())`` without copying ``data`` (unless its last 256 bytes are all whitespace)."""
    tail = data[-256:]
    kept = tail.rstrip()
    return len(data) - len(tail) + len(kept) if kept else len(data.rstrip())


def padded(text: bytes | memoryview) -> np.ndarray:
    """``text`` as uint8, after ``PAD`` bytes and before at least 24 (all ``~``), rounded up to whole 8-byte words:
    the buffer :func:`parse_tokens` reads; offset ``PAD + i`` is ``text[i]``."""
    buf = np.empty((PAD + len(text) + 24 + 7) // 8 * 8, dtype=np.uint8)
    buf[:PAD] = buf[PAD + len(text):] = ord("~")
    buf[PAD:PAD + len(text)] = np.frombuffer(text, dtype=np.uint8)
    return buf


def padded_lines(data: bytes, end: int) -> np.ndarray:
    """:func:`padded` of the lines ``data[:end]``, CR LF endings taken as LF (no copy of ``data`` without CRs)."""
    body = data[:end].replace(b"\r\n", b"\n") if data.find(b"\r", 0, end) >= 0 else memoryview(data)[:end]
    return padded(body)


def token_starts(ends: np.ndarray) -> np.ndarray:
    """Where each token of a :func:`padded` buffer starts, given where each ends (``ends``, the offsets of the one-byte
    separators after them): the first at ``PAD``, every other one byte after the previous token's end."""
    starts = np.empty_like(ends)
    starts[0] = PAD
    np.add(ends[:-1], 1, out=starts[1:])
    return starts


def parse_or_none(buf: np.ndarray, starts: np.ndarray, ends: np.ndarray,
                  convert: Callable[[bytes], float]) -> np.ndarray | None:
    """Every token as float64 ``(n,)``: :func:`parse_tokens`, then ``convert(token)`` (``float`` or the caller's
    rule) for each token it leaves; None as soon as one of those raises ValueError or is not finite."""
    values, left = parse_tokens(buf, starts, ends)
    if len(left):
        text, got = buf.data, []
        for a, b in zip(starts[left].tolist(), ends[left].tolist()):
            try:
                v = convert(text[a:b].tobytes())
            except ValueError:
                return None
            if not math.isfinite(v):
                return None
            got.append(v)
        values[left] = got
    return values


def parse_tokens(buf: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The tokens ``buf[starts[i]:ends[i]]`` (``buf`` from :func:`padded`; ``starts``, ``ends`` int64 ``(n,)``,
    ``PAD <= starts <= ends``) -> their float64 values ``(n,)`` and the indices ``(k,)`` of the tokens left
    unread (their values are meaningless).

    Read: a sign, then up to 16 characters of digits with at most one dot; that followed by an exponent (``e`` or
    ``E``, a sign, digits; within the last 8 characters) too, where M * 10^(exponent - q) is one multiplication or
    division by an exact power of ten (|exponent| <= 22 and |exponent - q| <= 22), unless there are few such
    (``_FEW`` or fewer tokens not plain). Every other token is left.
    """
    values = np.empty(len(starts))
    left = np.empty(len(starts), dtype=bool)
    _read(buf, starts, ends, values, left)
    rest = np.flatnonzero(left)
    # a few are left to the caller's float() as they are: a second pass costs more than it saves
    return values, (_exponents(buf, starts, ends, values, rest) if len(rest) > _FEW else rest)


def _exponents(buf: np.ndarray, starts: np.ndarray, ends: np.ndarray, values: np.ndarray,
               rest: np.ndarray) -> np.ndarray:
    """Of the tokens ``rest``, those that are a decimal, ``e`` or ``E`` and an integer: read into ``values``.
    Returns the others."""
    start, end = starts[rest], ends[rest]
    at = _marker(buf, start, end)                      # the exponent's 'e', or -1
    has = np.flatnonzero(at >= 0)
    if not len(has):
        return rest
    start, end, at = start[has], end[has], at[has]
    power, bad = np.empty(len(has)), np.empty(len(has), dtype=bool)
    _read(buf, at + 1, end, power, bad, integers=True)
    mantissa, bad_m = np.empty(len(has)), np.empty(len(has), dtype=bool)
    _read(buf, start, at, mantissa, bad_m, power=power)
    bad |= bad_m
    values[rest[has[~bad]]] = mantissa[~bad]
    keep = np.ones(len(rest), dtype=bool)
    keep[has[~bad]] = False
    return rest[keep]


def _marker(buf: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Offset int64 ``(n,)`` of the one ``e`` or ``E`` among each token's last 8 characters; -1 for none or more."""
    out = np.empty(len(starts), dtype=np.int64)
    words = buf.view(np.uint64)
    s = _scratch()
    for lo in range(0, len(starts), _CHUNK):
        start, end = starts[lo:lo + _CHUNK], ends[lo:lo + _CHUNK]
        n = len(start)
        w, f, t, idx, chars, one = s.w[:n], s.f[:n], s.t[:n], s.idx[:n], s.chars[:n], s.b1[:n]
        _window(words, end, 0, s, n, w)
        np.bitwise_or(w, _X20, out=w)
        np.bitwise_xor(w, _X65, out=w)                 # 'e', 'E' -> 0
        np.bitwise_and(w, _X7F, out=f)
        np.add(f, _X7F, out=f)
        np.bitwise_or(f, w, out=f)
        np.invert(f, out=f)
        np.bitwise_and(f, _X80, out=f)                 # 0x80 in each byte that is 0 now
        np.subtract(end, start, out=chars)
        _keep(chars, t)
        np.bitwise_and(f, t, out=f)                    # ... among the token's
        np.subtract(f, 1, out=t)
        np.bitwise_count(t, out=idx)                   # 8j + 7 for one, at byte j
        np.bitwise_and(idx, 7, out=s.c8[:n])
        np.equal(s.c8[:n], 7, out=one)
        np.right_shift(idx, 3, out=idx)
        o = out[lo:lo + n]
        np.subtract(end, 8, out=o)
        np.add(o, idx, out=o)
        o[~one] = -1
    return out


def _read(buf: np.ndarray, starts: np.ndarray, ends: np.ndarray, values: np.ndarray, left: np.ndarray, *,
          power: np.ndarray | None = None, integers: bool = False) -> None:
    """The plain decimals into ``values``, ``left`` set for the other tokens (with ``integers``, for any with a
    dot too); with ``power`` (float64 ``(n,)``) each value is times 10^power, rounded once."""
    words = buf.view(np.uint64)
    s = _scratch()
    for lo in range(0, len(starts), _CHUNK):
        start, end = starts[lo:lo + _CHUNK], ends[lo:lo + _CHUNK]
        n = len(start)
        c8, neg, dot, chars = s.c8[:n], s.neg[:n], s.dot[:n], s.chars[:n]
        w, idx, b2, x, p = s.w[:n], s.idx[:n], s.b2[:n], s.x[:n], s.p[:n]
        bad = left[lo:lo + n]
        buf.take(start, out=c8, mode="clip")
        np.equal(c8, ord("-"), out=neg)
        np.equal(c8, ord("+"), out=b2)
        np.bitwise_or(b2, neg, out=b2)
        np.subtract(end, start, out=chars)
        np.subtract(chars, b2, out=chars)              # characters after the sign
        shortest, longest = int(chars.min()), int(chars.max())
        # 9 to 16 characters: the ninth read alone, or (where more than a few are longer) 8 more
        limit = 16 if longest > 9 and np.count_nonzero(chars > 9) * 32 > n else min(longest, 9)
        bad[...] = False
        _window(words, end, 0, s, n, w)
        _digits(w, chars, s, n, idx, bad)
        np.not_equal(idx, 64, out=dot)
        if shortest <= 1:
            np.less_equal(chars, dot, out=b2)
            np.bitwise_or(bad, b2, out=bad)            # no digit: "", "-", "."
        if limit > 8:
            np.greater(chars, limit, out=b2)
            np.bitwise_or(bad, b2, out=bad)            # too long: left
        if limit == 9:
            _ninth(buf, end, s, n, w, bad)
        elif limit == 16:
            _head(words, end, s, n, w, bad)
        np.multiply(neg.view(np.uint8), 65, out=c8)
        np.add(idx, c8, out=idx)
        np.take(_TAIL, idx, out=p, mode="clip")        # +-10^q; NaN: two dots in the last 8 characters
        if limit == 9 and s.b3[:n].any():
            np.multiply(s.b3[:n], 1e8 - 1, out=x)
            np.add(x, 1, out=x)
            np.multiply(p, x, out=p)
        elif limit == 16:
            np.take(_HEAD, s.hidx[:n], out=x, mode="clip")
            np.multiply(p, x, out=p)
        np.copyto(x, w.view(np.int64), casting="unsafe")   # < 2^53: exact
        out = values[lo:lo + n]
        if power is None:
            np.divide(x, p, out=out)                   # the one rounding
        else:
            _scale(x, p, power[lo:lo + n], out, bad)
        np.isnan(out, out=b2)
        np.bitwise_or(bad, b2, out=bad)
        if integers:
            np.abs(p, out=p)
            np.not_equal(p, 1, out=b2)
            np.bitwise_or(bad, b2, out=bad)            # a dot


def _scale(m: np.ndarray, p: np.ndarray, power: np.ndarray, out: np.ndarray, bad: np.ndarray) -> None:
    """``out = m * 10^power / p`` (``p = +-10^q``) with one rounding; ``bad`` set where the power of ten it takes
    is not exact: ``|power| > 22`` or ``|power - q| > 22``."""
    size = np.abs(power)
    bad |= ~(size <= 22)                               # NaN too
    size[bad] = 0
    ten = _TENS.take(size.astype(np.intp))             # 10^|power|, exact
    d = np.where(power >= 0, p / ten, p * ten)         # +-10^(q - power): exact while it is at most 10^22
    bad |= np.abs(d) > 1e22
    np.divide(m, d, out=out)
    up = np.abs(d) < 1                                 # power > q: times 10^(power - q) (exact) instead
    out[up] = m[up] * (ten[up] / p[up])


def _keep(chars: np.ndarray, t: np.ndarray) -> None:
    """``t`` = the byte mask of a word's last ``chars`` bytes (``chars >= 0``; all of it from 8 on)."""
    np.left_shift(chars, 3, out=t.view(np.int64))
    np.right_shift(_ONES, t, out=t)                    # (a shift by 64 or more gives 0)
    np.invert(t, out=t)


def _scratch() -> SimpleNamespace:
    """This thread's scratch arrays, ``_CHUNK`` long (about 3 MiB, kept for the next call)."""
    s = getattr(_local, "scratch", None)
    if s is None:
        n = _CHUNK
        s = _local.scratch = SimpleNamespace(
            **{k: np.empty(n, np.uint64) for k in ("w", "hw", "t", "f", "o", "k", "r")},
            **{k: np.empty(n, bool) for k in ("neg", "dot", "b1", "b2", "b3", "b4")},
            c8=np.empty(n, np.uint8), idx=np.empty(n, np.uint8), hidx=np.empty(n, np.uint8),
            chars=np.empty(n, np.int64), n8=np.empty(n, np.int64), x=np.empty(n), p=np.empty(n))
    return s


def _window(words: np.ndarray, end: np.ndarray, back: int, s: SimpleNamespace, n: int, w: np.ndarray) -> None:
    """``w`` = the 8 bytes in front of offset ``end - back``, from the buffer's aligned ``words``."""
    o, k, r, t = s.o[:n], s.k[:n], s.r[:n], s.t[:n]
    np.subtract(end, 8 + back, out=o.view(np.int64))
    np.right_shift(o, 3, out=k)
    np.bitwise_and(o, 7, out=r)
    np.left_shift(r, 3, out=r)                         # bits into the aligned word
    ki = k.view(np.int64)
    words.take(ki, out=w, mode="clip")
    np.right_shift(w, r, out=w)
    np.add(ki, 1, out=ki)
    words.take(ki, out=t, mode="clip")
    np.subtract(64, r, out=r)
    np.left_shift(t, r, out=t)                         # a shift by 64 gives 0 (the window is aligned)
    np.bitwise_or(w, t, out=w)


def _digits(w: np.ndarray, keep: np.ndarray, s: SimpleNamespace, n: int, idx: np.ndarray, bad: np.ndarray) -> None:
    """In place: the window ``w`` -> the integer of its last ``keep`` characters without their dot; ``idx`` = the
    dot's popcount index (64: none); ``bad`` set where a byte is neither a digit nor that one dot."""
    f, t, low, b1 = s.f[:n], s.t[:n], s.r[:n], s.b1[:n]
    np.bitwise_xor(w, _X30, out=w)                     # '0'..'9' -> 0..9
    _keep(keep, t)
    np.bitwise_and(w, t, out=w)                        # bytes in front of the token -> 0
    np.bitwise_and(w, _X7F, out=f)
    np.add(f, _X76, out=f)
    np.bitwise_or(f, w, out=f)
    np.bitwise_and(f, _X80, out=f)                     # 0x80 in each byte above 9 (no carry crosses bytes)
    np.right_shift(f, 7, out=low)                      # 0x01 there
    np.multiply(low, 0x1E, out=t)
    np.bitwise_xor(w, t, out=w)                        # a dot there ('.' ^ '0' == 0x1E) -> 0
    np.multiply(low, 0xFF, out=t)
    np.bitwise_and(t, w, out=t)
    np.not_equal(t, 0, out=b1)                         # a flagged byte that was no dot
    np.bitwise_or(bad, b1, out=bad)
    np.subtract(f, 1, out=t)
    np.bitwise_count(t, out=idx)
    np.not_equal(f, 0, out=b1)
    np.subtract(low, b1, out=low)                      # with one flag, at byte j: the bytes below j
    np.bitwise_and(low, w, out=low)
    np.multiply(low, 255, out=low)
    np.add(w, low, out=w)                              # the digits in front of the dot move up over it
    for mul, shift, mask in _SWAR:
        np.multiply(w, mul, out=w)
        np.right_shift(w, shift, out=w)
        if mask is not None:
            np.bitwise_and(w, mask, out=w)


def _ninth(buf: np.ndarray, end: np.ndarray, s: SimpleNamespace, n: int, w: np.ndarray, bad: np.ndarray) -> None:
    """Tokens of 9 characters: a digit in front of a dot and 7 digits (``w += digit * 10^7``), or the dot in front
    of 8 digits (marked in ``s.b3``: the divisor is 10^8); ``bad`` set for any other (9 digits, two dots, junk)."""
    c8, dot, chars, t = s.c8[:n], s.dot[:n], s.chars[:n], s.t[:n]
    nine, digit, first_dot, ok = s.b1[:n], s.b2[:n], s.b3[:n], s.b4[:n]
    at = s.k[:n].view(np.int64)
    np.subtract(end, 9, out=at)
    buf.take(at, out=c8, mode="clip")
    np.bitwise_xor(c8, 0x30, out=c8)                   # the first character, '0'..'9' -> 0..9
    np.equal(chars, 9, out=nine)
    np.less_equal(c8, 9, out=digit)
    np.bitwise_and(digit, dot, out=digit)
    np.bitwise_and(digit, nine, out=digit)             # a digit, then the dot in the last 8
    np.equal(c8, 0x1E, out=first_dot)
    np.greater(first_dot, dot, out=first_dot)
    np.bitwise_and(first_dot, nine, out=first_dot)     # the dot, then 8 digits
    np.bitwise_or(digit, first_dot, out=ok)
    np.greater(nine, ok, out=ok)
    np.bitwise_or(bad, ok, out=bad)                    # any other nine characters
    np.multiply(c8, digit, out=c8)
    np.multiply(c8, _TEN7, out=t)
    np.add(w, t, out=w)


def _head(words: np.ndarray, end: np.ndarray, s: SimpleNamespace, n: int, w: np.ndarray, bad: np.ndarray) -> None:
    """Tokens of 9 to 16 characters: the 8 in front of the last 8, read like those (``s.hidx``: their dot), and
    ``w = head * 10^(digits in the last 8) + w``; ``bad`` set for two dots or an integer of 2^53 or more."""
    hw, hidx, dot, chars, n8, t, b2 = s.hw[:n], s.hidx[:n], s.dot[:n], s.chars[:n], s.n8[:n], s.t[:n], s.b2[:n]
    _window(words, end, 8, s, n, hw)
    head_n = s.k[:n].view(np.int64)
    np.subtract(chars, 8, out=head_n)
    np.maximum(head_n, 0, out=head_n)
    _digits(hw, head_n, s, n, hidx, bad)
    np.not_equal(hidx, 64, out=b2)
    np.bitwise_and(b2, dot, out=b2)
    np.bitwise_or(bad, b2, out=bad)                    # a dot in both parts
    np.minimum(chars, 8, out=n8)
    np.subtract(n8, dot, out=n8)                       # digits in the last 8
    _POW10.take(n8, out=t, mode="clip")
    np.multiply(hw, t, out=hw)
    np.add(w, hw, out=w)
    np.greater_equal(w, _EXACT, out=b2)
    np.bitwise_or(bad, b2, out=bad)
