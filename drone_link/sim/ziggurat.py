"""Standard normal draws for the simulated sensors, compiled: the ziggurat method of Marsaglia
and Tsang ("The Ziggurat Method for Generating Random Variables", J. Stat. Softw. 5(8), 2000;
docs/references.md [R-ZIGGURAT]) with 256 layers, on 32-bit words taken from a
``numpy.random.Generator``'s bit generator (``random_raw``).

Per draw one word: 8 bits pick the layer, 1 the sign, 23 the magnitude; the few draws that
fall outside a layer's rectangle (≈ 1.5 %) take further words from a spare pool for the
wedge test, the retry or the tail beyond ``r``. :func:`standard_normal` costs ≈ 0.4× numpy's
``Generator.standard_normal`` (float32) here: the sign without a branch and no per-draw call
through the bit generator. The numbers are standard normal, not numpy's sequence: a seed
gives its own stream.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_LAYERS = 256
_R = 3.6541528853610088
"""Start of the tail [σ] of the 256-layer ziggurat (Marsaglia & Tsang 2000)."""
_V = 0.00492867323399
"""Area of each layer (and of the base strip with the tail)."""
_SCALE = float(1 << 23)
_POOL_FRACTION = 1 / 16
"""Spare words per draw, ≈ 4× what the draws outside the rectangles need on average."""


def _tables() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(k, w, f)``: acceptance bounds (uint32, on the 23-bit magnitude), widths per
    magnitude unit and densities ``exp(−x²/2)`` of the layer edges (zigset of the paper)."""
    k = np.zeros(_LAYERS, np.uint32)
    w = np.zeros(_LAYERS)
    f = np.zeros(_LAYERS)
    dn = tn = _R
    q = _V / math.exp(-0.5 * dn * dn)
    k[0] = int(dn / q * _SCALE)
    k[1] = 0
    w[0] = q / _SCALE
    w[_LAYERS - 1] = dn / _SCALE
    f[0] = 1.0
    f[_LAYERS - 1] = math.exp(-0.5 * dn * dn)
    for i in range(_LAYERS - 2, 0, -1):
        dn = math.sqrt(-2.0 * math.log(_V / dn + math.exp(-0.5 * dn * dn)))
        k[i + 1] = int(dn / tn * _SCALE)
        tn = dn
        f[i] = math.exp(-0.5 * dn * dn)
        w[i] = dn / _SCALE
    return k, w, f


_K, _W, _F = _tables()


def standard_normal(n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` standard normal draws (float32) from ``rng``'s bit generator."""
    out = np.empty(n, np.float32)
    if n == 0:
        return out
    words = _words(n + int(n * _POOL_FRACTION) + 64, rng)
    pool = words[n:]
    while not _fill(words[:n], pool, _K, _W, _F, out):  # the pool ran out: extend, redo
        pool = np.concatenate([pool, _words(pool.size, rng)])
    return out


def _words(n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` random 32-bit words (from 64-bit raw draws)."""
    raw = np.asarray(rng.bit_generator.random_raw((n + 1) // 2), np.uint64)
    return raw.view(np.uint32)[:n]


@numba.njit(cache=True)
def _fill(
    words: np.ndarray,
    pool: np.ndarray,
    k: np.ndarray,
    w: np.ndarray,
    f: np.ndarray,
    out: np.ndarray,
) -> bool:
    """``out[i]`` from ``words[i]``, spare words from ``pool``; False when it ran out."""
    used = np.zeros(1, np.int64)
    for i in range(words.shape[0]):
        word = words[i]
        layer = int(word & np.uint32(0xFF))
        magnitude = word >> np.uint32(9)
        if magnitude < k[layer]:  # inside the layer's rectangle
            sign = 1.0 - 2.0 * np.float64((word >> np.uint32(8)) & np.uint32(1))
            out[i] = sign * (magnitude * w[layer])
            continue
        x = _outside_rectangle(word, pool, used, k, w, f)
        if np.isnan(x):
            return False
        out[i] = x
    return True


@numba.njit(cache=True)
def _uniform(word: np.uint32) -> float:
    """A uniform number in [0, 1) from the top 24 bits of ``word``."""
    return (word >> np.uint32(8)) * (1.0 / 16777216.0)


@numba.njit(cache=True)
def _outside_rectangle(
    word: np.uint32, pool: np.ndarray, used: np.ndarray, k: np.ndarray, w: np.ndarray, f: np.ndarray
) -> float:
    """The draw of a ``word`` outside its layer's rectangle: the wedge test, a retry with
    the next spare word, or the tail; spare words from ``pool`` at ``used[0]``; NaN when the
    pool ran out."""
    while True:
        layer = int(word & np.uint32(0xFF))
        negative = (word >> np.uint32(8)) & np.uint32(1)
        magnitude = word >> np.uint32(9)
        x = magnitude * w[layer]
        if magnitude < k[layer]:
            return -x if negative else x
        if used[0] + 2 > pool.shape[0]:
            return np.nan
        if layer == 0:  # the tail beyond r (Marsaglia 1964)
            while True:
                if used[0] + 2 > pool.shape[0]:
                    return np.nan
                xx = -math.log1p(-_uniform(pool[used[0]])) / _R
                yy = -math.log1p(-_uniform(pool[used[0] + 1]))
                used[0] += 2
                if yy + yy > xx * xx:
                    return -(_R + xx) if negative else _R + xx
        u = _uniform(pool[used[0]])
        used[0] += 1
        if f[layer] + u * (f[layer - 1] - f[layer]) < math.exp(-0.5 * x * x):
            return -x if negative else x
        word = pool[used[0]]
        used[0] += 1
