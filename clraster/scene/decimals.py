"""Decimal fractions read as integers: the parser's fast path for lists of floats.

numpy's float reading (``np.fromstring(..., float64, sep=" ")``) costs about 85 ns a number
here, its integer reading about 18.  A list whose every token is a decimal fraction with a
point (``-12.5``, ``0.250000``, ``.5``, ``3.``) is read as the integers its digits make
with the points deleted, m, and each value is m / 10**k for the k digits after its point.
That is exact: while |m| < 2**53 and k <= 22 both m and 10**k are float64 values, and one
IEEE division rounds the exact quotient m / 10**k correctly, as a correctly rounding
reader (numpy's, Python's) rounds the decimal (Clinger's fast path).  A list that
does not fit (an exponent, nan, inf, a token without a point, more than 15-16 digits, a
stray sign, tokens with different numbers of digits after the point) goes back to numpy's
float reading, so each result is bit for bit numpy's."""
import re

import numpy as np

#: 10**k for k up to 22: the powers of ten float64 holds exactly
EXACT_TENS = np.array([float(10 ** k) for k in range(23)])
#: magnitudes up to this are integers float64 holds exactly
EXACT_INT = 2 ** 53
_SPACE, _POINT, _MINUS, _ZERO = 32, 46, 45, 48
_INTEGER = re.compile(rb"[+-]?[0-9]+")
#: points looked at before the passes over the whole list
LOOK_AHEAD = 16


def read_decimals(flat, count):
    """float64 values of the ``count`` tokens of ``flat`` (bytes of a numeric list, every
    separator a space), or None when some token is not a decimal fraction this path reads
    exactly, or the tokens differ in their digits after the point (the caller reads the list
    with numpy's float reader then)."""
    if count == 0 or flat.find(b".") < 0:
        return None                           # (lists of integers)
    if not _same_widths_ahead(flat):
        return None                           # (mixed widths, seen in the first tokens)
    if flat.translate(None, b"0123456789+-. "):
        return None                           # another character: an exponent, nan, inf
    flat += b" "                              # every token ends at a space
    u = np.frombuffer(flat, np.uint8)
    points = np.flatnonzero(u == _POINT)
    if len(points) != count:                  # a token without a point, or with two
        return None
    digits = _fraction_digits(flat, u, points)
    if digits is None:
        return None
    # the points deleted: each token its sign and digits (a sign anywhere else, two signs,
    # is a token numpy's integer reading refuses, but for the last token, where it stops
    # without looking: that one is checked here)
    whole = flat.translate(None, b".")
    stripped = whole.rstrip(b" ")
    if not _INTEGER.fullmatch(stripped, stripped.rfind(b" ") + 1):
        return None
    try:
        mantissa = np.fromstring(whole, np.int64, count=count, sep=" ")
    except ValueError:
        return None
    # (numpy saturates an integer past int64, which this bound also refuses)
    if not (mantissa.max() < EXACT_INT and mantissa.min() > -EXACT_INT):
        return None
    values = mantissa / EXACT_TENS[digits]
    zero = np.flatnonzero(mantissa == 0)
    if zero.size and b"-" in flat:
        values[zero[_negative(u, points[zero])]] = -0.0
    return values


def _same_widths_ahead(flat):
    """Whether the first LOOK_AHEAD points of ``flat`` each have as many characters after
    them to the next space: a few C-speed finds that turn a list of mixed widths away before
    any pass over the whole list."""
    point = flat.find(b".")
    width = flat.find(b" ", point) - point
    for _ in range(LOOK_AHEAD):
        point = flat.find(b".", point + 1)
        if point < 0:
            return True
        end = flat.find(b" ", point)
        if (end if end >= 0 else len(flat)) - point != width:
            return False
    return True


def _fraction_digits(flat, u, points):
    """The digits after the point, when every token has as many (as an exporter's "%f"
    writes them) and at most 22, else None; also None when a token is only a point (and a
    sign).  Each point followed by that many digits and a space also proves that no token
    holds two points, since the points are as many as the tokens.  ``flat`` ends with a
    space."""
    digits = flat.find(b" ", int(points[0])) - int(points[0]) - 1
    if digits > 22 or int(points[-1]) + digits + 1 >= u.size:
        return None
    same = u[points + (digits + 1)] == _SPACE
    for j in range(1, digits + 1):
        same &= (u[points + j] - _ZERO) < 10
    if not same.all():
        return None
    if digits == 0:                           # "3." needs its digit before the point
        before = points - 1
        if not ((before >= 0).all() and ((u[before] - _ZERO) < 10).all()):
            return None
    return digits


def _negative(u, points):
    """For tokens whose value is zero, at their ``points``: whether the token has a minus
    sign (the run of '0' before the point passed, the character before it is '-')."""
    at = points - 1
    while True:
        inside = at >= 0
        zero_digit = inside & (u[np.maximum(at, 0)] == _ZERO)
        if not zero_digit.any():
            break
        at = at - zero_digit
    return (at >= 0) & (u[np.maximum(at, 0)] == _MINUS)
