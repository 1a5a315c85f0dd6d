"""``"%.10g" % x`` for a block of float64 rows, in numba: the same bytes as Python's formatter.

Python's ``%.10g`` prints the correctly rounded 10 significant digits N (10^9 <= N < 10^10,
decimal exponent X of the value): fixed notation with 9 - X decimals when -4 <= X < 10,
else ``d.ddddddddde±XX``; trailing zeros (and a bare ``.``) stripped; ``-0`` for -0.0,
``inf``/``-inf``. Here y = |x| 10^(9-X) is one correctly rounded multiplication (or
division) by an exactly representable power of ten (|9 - X| <= 22), so y is within half an
ulp (< 1e-6) of the exact product: N = round(y) is the correctly rounded digit string
unless the exact product's fraction lies within ``_TIE`` of one half. Those values, and those
whose power of ten is not exact (|x| < 1e-13 or >= 1e32), are *flagged*: the caller formats
them with Python's ``%`` and :func:`write_rows` copies that text in. NaN is written as
nothing (pandas' ``na_rep``).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

_TIE = 4e-6  # flag when |frac(y) - 1/2| < this: 4 ulps of y in [1e9, 1e10)
_POW10 = np.array([10.0 ** k for k in range(23)])  # exact in float64 up to 10^22
MAX_CHARS = 18  # "-1.234567891e-100" is 17, plus the separator


@nb.njit(cache=True, nogil=True)
def _digits(x, pow10):
    """(N, X, flag) for finite x != 0: N the 10 significant digits, X the decimal exponent."""
    a = abs(x)
    e = int(np.floor(np.log10(a)))
    y = 0.0
    ok = False
    for _ in range(3):
        k = 9 - e
        if k > 22 or k < -22:
            return 0, 0, True
        y = a * pow10[k] if k >= 0 else a / pow10[-k]
        if y < 1e9:
            e -= 1
        elif y >= 1e10:
            e += 1
        else:
            ok = True
            break
    if not ok:
        return 0, 0, True
    f = y - np.floor(y)
    if abs(f - 0.5) < _TIE:
        return 0, 0, True
    n = int(np.floor(y + 0.5))
    if n >= 10_000_000_000:
        n //= 10
        e += 1
    return n, e, False


@nb.njit(cache=True, nogil=True)
def _put_exponent(buf, pos, v):
    """Write 0 <= v <= 999 with at least two digits; return the new position."""
    if v >= 100:
        buf[pos] = 48 + v // 100
        pos += 1
    buf[pos] = 48 + (v // 10) % 10
    buf[pos + 1] = 48 + v % 10
    return pos + 2


@nb.njit(cache=True, nogil=True)
def digits_of(block, pow10, nd, ex, flags):
    """Per value of a (rows, cols) block: its digits ``nd``, exponent ``ex`` and whether Python
    must format it (``flags``; see the module docstring). Returns the number flagged."""
    r, c = block.shape
    count = 0
    for i in range(r):
        for j in range(c):
            x = block[i, j]
            flags[i, j] = False
            if x != x or x == 0.0 or x == np.inf or x == -np.inf:
                continue
            n, e, f = _digits(x, pow10)
            nd[i, j] = n
            ex[i, j] = e
            flags[i, j] = f
            count += f
    return count


@nb.njit(cache=True, nogil=True)
def write_rows(block, nd, ex, flags, text, starts, buf):
    """The block's CSV text into ``buf`` (uint8, at least rows * cols * MAX_CHARS long); flagged
    values copy ``text[starts[m]:starts[m + 1]]`` (m counts flagged values row-major). Returns
    the number of bytes written."""
    r, c = block.shape
    pos = 0
    m = 0
    digits = np.empty(10, np.uint8)
    for i in range(r):
        for j in range(c):
            if j:
                buf[pos] = 44  # ','
                pos += 1
            x = block[i, j]
            if flags[i, j]:
                for p in range(starts[m], starts[m + 1]):
                    buf[pos] = text[p]
                    pos += 1
                m += 1
                continue
            if x != x:  # NaN: an empty field
                continue
            neg = math.copysign(1.0, x) < 0.0
            if neg:
                buf[pos] = 45  # '-'
                pos += 1
            if x == 0.0:
                buf[pos] = 48
                pos += 1
                continue
            if x == np.inf or x == -np.inf:
                buf[pos] = 105
                buf[pos + 1] = 110
                buf[pos + 2] = 102  # 'inf'
                pos += 3
                continue
            n, e = nd[i, j], ex[i, j]
            for d in range(9, -1, -1):
                digits[d] = 48 + n % 10
                n //= 10
            last = 9  # strip trailing zeros
            while last > 0 and digits[last] == 48:
                last -= 1
            if -4 <= e < 10:
                if e >= 0:
                    for d in range(e + 1):
                        buf[pos] = digits[d]
                        pos += 1
                    if last > e:
                        buf[pos] = 46  # '.'
                        pos += 1
                        for d in range(e + 1, last + 1):
                            buf[pos] = digits[d]
                            pos += 1
                else:
                    buf[pos] = 48
                    buf[pos + 1] = 46  # '0.'
                    pos += 2
                    for _ in range(-e - 1):
                        buf[pos] = 48
                        pos += 1
                    for d in range(last + 1):
                        buf[pos] = digits[d]
                        pos += 1
            else:
                buf[pos] = digits[0]
                pos += 1
                if last > 0:
                    buf[pos] = 46
                    pos += 1
                    for d in range(1, last + 1):
                        buf[pos] = digits[d]
                        pos += 1
                buf[pos] = 101  # 'e'
                buf[pos + 1] = 45 if e < 0 else 43
                pos += 2
                pos = _put_exponent(buf, pos, abs(e))
        buf[pos] = 10  # '\n'
        pos += 1
    return pos


class Formatter:
    """Scratch arrays for blocks of up to ``rows`` x ``cols`` values (allocated once)."""

    def __init__(self, rows: int, cols: int):
        self.nd = np.zeros((rows, cols), np.int64)
        self.ex = np.zeros((rows, cols), np.int64)
        self.flags = np.zeros((rows, cols), np.bool_)
        self.buf = np.empty(rows * cols * MAX_CHARS + rows, np.uint8)

    def __call__(self, block: np.ndarray) -> bytes:
        return format_block(block, self)


def format_block(block: np.ndarray, fm: Formatter) -> bytes:
    """CSV bytes of a C-contiguous float64 (rows, cols) block, ``"%.10g"`` per value."""
    r, c = block.shape
    nd, ex, flags = fm.nd[:r, :c], fm.ex[:r, :c], fm.flags[:r, :c]
    if digits_of(block, _POW10, nd, ex, flags):
        vals = block[flags].tolist()
        parts = [("%.10g" % v).encode() for v in vals]
        starts = np.zeros(len(parts) + 1, np.int64)
        starts[1:] = np.cumsum([len(p) for p in parts])
        text = np.frombuffer(b"".join(parts), np.uint8)
    else:
        starts = np.zeros(1, np.int64)
        text = np.zeros(0, np.uint8)
    n = write_rows(block, nd, ex, flags, text, starts, fm.buf)
    return fm.buf[:n].tobytes()
