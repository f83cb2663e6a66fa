"""``"%.10g"`` of a table of floats in compiled code: the text Python's ``%`` gives, character for
character (tested on millions of values against it), for `atomic_files.csv_bytes`.

A logged run's ``trajectory.csv`` is 80,000 numbers; Python formats them at ~200 ns each (its
correctly rounded ``dtoa``), most of writing the file. Here each finite value ``a = m 2^E`` is scaled
to ten significant digits with exact integer arithmetic (``m 5^s`` in 128 bits, or an integer
division), rounded half to even on the exact remainder (what a correctly rounded conversion
does), and laid out by ``%g``'s rules: fixed notation for decimal exponents -4..9, else
``d.ddde±XX``, trailing zeros dropped; ``nan`` (any sign), ``inf``, ``-inf``, ``-0``. Values outside
``[1e-17, 4e18)`` in magnitude (and subnormals) are left to Python (`format_rows` fills them in).
"""

from __future__ import annotations

import numpy as np

from auv_mj.jit import kernel

__all__ = ["format_rows", "SLOT"]

#: bytes per value: the text (17 at most: ``-1.234567891e-100``) and the digits' scratch space
SLOT = 32
_SCRATCH = 22
_U = np.uint64
_M32, _S32, _S63, _ONE, _ZERO = _U(0xFFFFFFFF), _U(32), _U(63), _U(1), _U(0)
_MANT, _HIDDEN, _EXP = _U((1 << 52) - 1), _U(1 << 52), _U(0x7FF)
_E9, _E10 = _U(10**9), _U(10**10)
_POW5 = np.array([5**k for k in range(28)], dtype=np.uint64)
_POW10 = np.array([10**k for k in range(20)], dtype=np.uint64)
_LO, _HI = 1e-17, 4e18
_TEN = _U(10)


@kernel
def _mul128(a, b):
    """(hi, lo) words of the 128-bit product of two uint64."""
    a0, a1, b0, b1 = a & _M32, a >> _S32, b & _M32, b >> _S32
    p00, p01, p10, p11 = a0 * b0, a0 * b1, a1 * b0, a1 * b1
    mid = (p00 >> _S32) + (p01 & _M32) + (p10 & _M32)
    return p11 + (p01 >> _S32) + (p10 >> _S32) + (mid >> _S32), (p00 & _M32) | (mid << _S32)


@kernel
def _cmp(ah, al, bh, bl) -> int:
    if ah != bh:
        return 1 if ah > bh else -1
    if al != bl:
        return 1 if al > bl else -1
    return 0


@kernel
def _scaled(m, e, s):
    """(floor(m 2^e 10^s), sign of its fraction - 1/2), exactly; (-1, 0) when it does not fit 63 bits."""
    if s >= 0:
        if s >= 28:
            return -1, 0
        hi, lo = _mul128(m, _POW5[s])
        sh = e + s
        if sh >= 0:   # an integer
            if hi != _ZERO or sh >= 63 or (lo >> _U(63 - sh)) != _ZERO:
                return -1, 0
            return np.int64(lo << _U(sh)), -1
        k = -sh
        if k >= 128:
            return 0, -1
        if k >= 64:
            j = k - 64
            q = hi >> _U(j)
            rh = hi & ((_ONE << _U(j)) - _ONE) if j > 0 else _ZERO
            rl = lo
            hh, hl = (_ONE << _U(j - 1), _ZERO) if j > 0 else (_ZERO, _ONE << _S63)
        else:
            if (hi >> _U(k)) != _ZERO:
                return -1, 0
            q = (lo >> _U(k)) | (hi << _U(64 - k)) if hi != _ZERO else lo >> _U(k)
            rh, rl = _ZERO, lo & ((_ONE << _U(k)) - _ONE)
            hh, hl = _ZERO, _ONE << _U(k - 1)
        if (q >> _S63) != _ZERO:
            return -1, 0
        return np.int64(q), _cmp(rh, rl, hh, hl)
    t = -s
    if t >= 19:
        return 0, -1
    d10 = _POW10[t]
    if e >= 0:
        if e >= 11:
            return -1, 0
        a = m << _U(e)
        q, r, d = a // d10, a % d10, d10
    else:
        if -e >= 64 or (d10 >> _U(63 + e)) != _ZERO:
            return 0, -1
        d = d10 << _U(-e)
        q, r = m // d, m % d
    return np.int64(q), _cmp(_ZERO, r, _ZERO, d - r)


@kernel
def _put(slot, p, text0, text1, text2, n) -> int:
    """Up to three ASCII codes into slot[p:]; returns the next position."""
    slot[p] = text0
    if n > 1:
        slot[p + 1] = text1
    if n > 2:
        slot[p + 2] = text2
    return p + n


@kernel
def _g10(v, b, slot) -> int:
    """``"%.10g" % v`` into `slot` (its length), or -1 where Python must do it."""
    neg = (b >> _S63) != _ZERO
    ef = (b >> _U(52)) & _EXP
    f = b & _MANT
    if ef == _EXP:
        if f != _ZERO:
            return _put(slot, 0, 110, 97, 110, 3)                                # nan
        p = _put(slot, 0, 45, 0, 0, 1) if neg else 0
        return _put(slot, p, 105, 110, 102, 3)                                   # inf
    if ef == _ZERO:
        if f != _ZERO:
            return -1                                                            # subnormal
        p = _put(slot, 0, 45, 0, 0, 1) if neg else 0
        return _put(slot, p, 48, 0, 0, 1)                                        # 0
    a = abs(v)
    if not (a >= _LO and a < _HI):
        return -1
    m = f | _HIDDEN
    e = np.int64(ef) - 1075
    x10 = np.int64(np.floor(np.log10(a)))
    q, c = np.int64(-1), 0
    found = False
    for _ in range(4):   # the estimate of the decimal exponent is right, or one off
        q, c = _scaled(m, e, 9 - x10)
        if q < 0 or q >= np.int64(_E10):
            x10 += 1
        elif q < np.int64(_E9):
            x10 -= 1
        else:
            found = True
            break
    if not found:
        return -1
    if c > 0 or (c == 0 and q % 2 == 1):   # half to even, on the exact remainder
        q += 1
    if q == np.int64(_E10):
        q = np.int64(_E9)
        x10 += 1
    for i in range(9, -1, -1):   # the ten digits, into the scratch space
        slot[_SCRATCH + i] = 48 + q % 10
        q //= 10
    n = 10
    while n > 1 and slot[_SCRATCH + n - 1] == 48:
        n -= 1
    p = _put(slot, 0, 45, 0, 0, 1) if neg else 0
    if -4 <= x10 < 10:
        if x10 >= 0:
            for i in range(x10 + 1):
                slot[p] = slot[_SCRATCH + i] if i < n else 48
                p += 1
            if n > x10 + 1:
                slot[p] = 46
                p += 1
                for i in range(x10 + 1, n):
                    slot[p] = slot[_SCRATCH + i]
                    p += 1
        else:
            p = _put(slot, p, 48, 46, 0, 2)
            for _ in range(-x10 - 1):
                slot[p] = 48
                p += 1
            for i in range(n):
                slot[p] = slot[_SCRATCH + i]
                p += 1
        return p
    slot[p] = slot[_SCRATCH]
    p += 1
    if n > 1:
        slot[p] = 46
        p += 1
        for i in range(1, n):
            slot[p] = slot[_SCRATCH + i]
            p += 1
    p = _put(slot, p, 101, 45 if x10 < 0 else 43, 0, 2)
    x = -x10 if x10 < 0 else x10
    if x >= 100:
        p = _put(slot, p, 48 + x // 100, 48 + (x // 10) % 10, 48 + x % 10, 3)
    else:
        p = _put(slot, p, 48 + x // 10, 48 + x % 10, 0, 2)
    return p


@kernel
def _format_all(values, bits, slots, lengths) -> int:
    """`_g10` of every value into its slot; returns how many are left to Python (length -1)."""
    left = 0
    for k in range(values.size):
        lengths[k] = _g10(values[k], bits[k], slots[k])
        if lengths[k] < 0:
            left += 1
    return left


@kernel
def _join(slots, lengths, m, out) -> int:
    """The slots laid out as rows of `m` values, comma-separated, each row ending in a newline."""
    p = 0
    for k in range(lengths.size):
        for i in range(lengths[k]):
            out[p] = slots[k, i]
            p += 1
        out[p] = 10 if (k + 1) % m == 0 else 44
        p += 1
    return p


def format_rows(data: np.ndarray) -> bytes:
    """``"".join(",".join("%.10g" % v for v in row) + "\\n" for row in data)`` of a 2-D float
    array, as ASCII bytes."""
    data = np.ascontiguousarray(data, dtype=np.float64)
    if data.ndim != 2:
        raise ValueError(f"a table of rows is 2-D (got shape {data.shape})")
    if not data.size:
        return b""
    values = data.ravel()
    slots = np.empty((values.size, SLOT), np.uint8)
    lengths = np.empty(values.size, np.int64)
    if _format_all(values, values.view(np.uint64), slots, lengths):
        for k in np.flatnonzero(lengths < 0).tolist():
            text = ("%.10g" % values[k]).encode("ascii")   # noqa: UP031  (the text of %, which this is)
            slots[k, : len(text)] = np.frombuffer(text, np.uint8)
            lengths[k] = len(text)
    out = np.empty(int(lengths.sum()) + values.size, np.uint8)
    return out[: _join(slots, lengths, data.shape[1], out)].tobytes()
