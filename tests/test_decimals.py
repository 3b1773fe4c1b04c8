"""The parser's decimal-fraction reader against numpy's float reading, bit for bit."""
import random
import re

import numpy as np
import pytest

from clraster.scene.decimals import read_decimals

_NUMBER = re.compile(rb"[+-]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|nan|inf(?:inity)?)", re.I)


def numpy_floats(flat, count):
    """numpy's reading as the parser trusts it (its last token checked), or None."""
    tokens = flat.split()
    if len(tokens) != count or not _NUMBER.fullmatch(tokens[-1]):
        return None
    try:
        return np.fromstring(flat, np.float64, count=count, sep=" ")
    except ValueError:
        return None


def same_bits(a, b):
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.mark.parametrize("text", [
    b"0.5", b"-0.5", b"+0.5", b".5", b"-.5", b"3.", b"-3.", b"0.000000", b"-0.000000",
    b"-000.0", b"+0.0", b"-0.", b"1.5 -2.25 3.125", b"  1.000000   -2.500000  ",
    b"0.1 0.2 0.30000000000000004", b"123456789012345.6", b"9007199254740.991",
    b"0.0000000000000000000001", b"1.2345678901234567890123", b"-1.5 -0.0 0.0 -0.0",
    b"007.50 0.070", b"1.5 0.25 1.0 0.125 6.0"])
def test_decimal_lists_read_as_numpy_reads_them(text):
    count = len(text.split())
    ref = numpy_floats(text, count)
    got = read_decimals(text, count)
    assert ref is not None
    if got is not None:
        assert same_bits(got, ref), (text, got, ref)


@pytest.mark.parametrize("text", [
    b"1 2 3", b"1.5 2", b"1e5", b"1.5e5 2.5", b"nan", b"inf", b"0x1.5", b"1.2.3",
    b"1.5-2.5", b"1.5- 2.5", b"--1.5", b"+-1.5", b"-. 1.5", b". 1.5", b"1-2.5",
    b"12345678901234567.5", b"99999999999999999999.5", b"-99999999999999999999.5",
    b"1." + b"0" * 23, b"1.5 2.5.5"])
def test_what_the_digits_cannot_carry_goes_back_to_numpy(text):
    """Tokens without a point, with an exponent, letters, two points or stray signs, or
    more digits than float64 holds exactly: None, and the caller reads them with numpy."""
    assert read_decimals(text, len(text.split())) is None


def test_negative_zero_keeps_its_sign():
    got = read_decimals(b"-0.000000 0.000000 -00.000000 -0.500000 +0.000000", 5)
    assert same_bits(got, np.array([-0.0, 0.0, -0.0, -0.5, 0.0]))
    assert np.signbit(got).tolist() == [True, False, True, True, False]


def _token(rng):
    sign = rng.choice(["", "", "-", "+"])
    whole = "".join(rng.choice("0123456789") for _ in range(rng.choice([0, 1, 1, 2, 3, 8, 15,
                                                                         17, 19])))
    frac = "".join(rng.choice("0123456789") for _ in range(rng.choice([0, 1, 2, 6, 6, 9, 22,
                                                                        23])))
    r = rng.random()
    if r < 0.03:
        return sign + whole + "e" + str(rng.randint(-30, 30))
    if r < 0.06:
        return sign + "0" * rng.randint(0, 2) + "." + "0" * rng.randint(0, 6)
    if r < 0.08:
        return rng.choice(["-", "+", ".", "-.", "1.2.3", "1.5-", "--1.0", "1-2.0", "nan", "7"])
    return sign + whole + "." + frac


@pytest.mark.parametrize("seed", range(4))
def test_random_lists_bit_for_bit(seed):
    """Random lists, as exporters write them (one width after the point) and mixed: where
    the reader answers, its answer is numpy's bit for bit; where numpy refuses the list, the
    reader does too."""
    rng = random.Random(seed)
    answered = 0
    for _ in range(3000):
        n = rng.choice([1, 2, 3, 7, 40])
        if rng.random() < 0.5:
            tokens = [_token(rng) for _ in range(n)]
        else:
            k = rng.choice([1, 4, 6])
            tokens = [rng.choice(["", "-"]) + str(rng.randint(0, 10 ** rng.randint(0, 9))) + "."
                      + "".join(rng.choice("0123456789") for _ in range(k)) for _ in range(n)]
        flat = (rng.choice(["", " "]) + rng.choice([" ", "  "]).join(tokens)
                + rng.choice(["", " "])).encode()
        if any(t in ("-", "+", ".") for t in tokens) or not _NUMBER.fullmatch(tokens[-1].encode()):
            continue                          # the parser refuses these before reading
        ref = numpy_floats(flat, n)
        got = read_decimals(flat, n)
        if ref is None:
            assert got is None, flat
            continue
        if got is not None:
            answered += 1
            assert same_bits(got, ref), (flat, got, ref)
    assert answered > 600                     # the fast path is taken, not only refused


def _points_of(text):
    from clraster.scene.vrml_parse import parse_text
    from clraster.scene.warnings_log import WarningLog
    root = parse_text("#VRML V1.0 ascii\n" + text, "d.wrl", WarningLog())
    found = []
    stack = [root]
    while stack:
        node = stack.pop()
        if node.type == "Coordinate3":
            found.append(node.fields["point"])
        stack.extend(node.children)
    return found


@pytest.mark.parametrize("numbers", [
    "-0.000000 0.500000 1.250000, 2.000000 -0.000000 -3.125000",      # one width: digits
    "-0.0 0.5 1.25, 2 -0.0 -3.125",                                   # mixed: numpy
    "1e-3 -0.0 0.5, 1.000000 2.000000 3.000000",                      # an exponent: numpy
    "0.1 0.2 0.3, 0.4 0.5 0.6"])
def test_parsed_points_are_the_decimal_values(numbers):
    """Small lists (joined with other lists) and a large one (its own block), whichever
    reader takes them: the values Python's float gives, negative zeros kept."""
    small = "".join(f"Separator {{ Coordinate3 {{ point [ {numbers} ] }} }}\n" for _ in range(3))
    large = "Coordinate3 { point [ " + ", ".join([numbers] * 20000) + " ] }\n"
    expected = np.array([float(t) for t in numbers.replace(",", " ").split()]).reshape(-1, 3)
    for found in (_points_of(small), _points_of(large)):
        for points in found:
            reps = len(points) // len(expected)
            assert same_bits(points, np.tile(expected, (reps, 1)))
