"""Counter-based random numbers: every draw is a pure function of (seed, stream, counter).

A run's random numbers must not depend on how runs are batched, chunked or spread over
threads and workers, and preparing them must cost no per-seed Python work. A counter-based
generator gives both: draw ``i`` of stream ``s`` of seed ``seed`` is computed directly as

    key      = mix64(mix64(seed ⊕ SEED_SALT) + s·GOLDEN)
    bits(i)  = mix64(key + (i + 1)·GOLDEN)                      (64 random bits)
    u(i)     = (bits(i) >> 11) · 2⁻⁵³                           (uniform on [0, 1))

``mix64`` is the SplitMix64 output function (Steele, Lea and Flood, "Fast splittable
pseudorandom number generators", OOPSLA 2014), so ``bits(0), bits(1), …`` is exactly the
SplitMix64 sequence started from state ``key``; SplitMix64 passes BigCrush. Distinct streams
start at keys that are themselves mixed, so two streams overlap only if their keys fall
within a few thousand ``GOLDEN`` steps of each other on a 2⁶⁴ cycle (probability ≈ 10⁻¹⁵
for the runs of a large sweep).

Standard normal draws use the ziggurat method with 128 layers in the form of Doornik
("An improved ziggurat method to generate normal random samples", 2005): normal ``i`` of a
stream starts from the 64-bit word ``w₀ = bits(i)``; its low 7 bits pick a layer and its top
53 bits give a uniform ``u`` on [-1, 1); ``u·x[layer]`` is accepted at once when it lies
inside the layer's rectangle (about 98.8 % of draws), otherwise the wedge (or, for the base
layer, the tail beyond R = 3.4426) is sampled exactly by rejection from the further words
``w_t = mix64(w₀ + t·GOLDEN)``. The method is exact: the draws are N(0, 1) up to the 53-bit
resolution of the uniforms, and each costs about one mix and one table look-up.

Streams used by the simulator (``STREAM_*``): the target's mobility, the fading of each
receive antenna, the Wi-Fi interference of the radio stage (``hotcold.interference``), and
the policy's own draws (the particle filter's), each apart from the others so that a stage
or a policy that draws leaves every other stream, and so the common random numbers of the
other policies, unchanged. The compiled functions are plain numba functions, usable from
any kernel.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hotcold import _numba_start

__all__ = [
    "STREAM_FADING",
    "STREAM_INTERFERENCE",
    "STREAM_MOBILITY",
    "STREAM_POLICY",
    "normal",
    "stream_key",
    "stream_keys",
    "uniform",
]

_numba_start.start()  # every compiled stage imports this module first

STREAM_MOBILITY = 0
STREAM_FADING = 1  # antenna a uses stream STREAM_FADING + a
STREAM_INTERFERENCE = 16  # after the antennas' streams, with room for more antennas
STREAM_POLICY = 17  # the policy's own random numbers

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_SEED_SALT = np.uint64(0x6A09E667F3BCC908)  # fractional bits of sqrt(2): separates seed 0
_TWO_M53 = 1.0 / 9007199254740992.0  # 2⁻⁵³


@njit(cache=True, nogil=True, inline="always")
def mix64(z: np.uint64) -> np.uint64:
    """The SplitMix64 output function (a bijection on 64-bit words)."""
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


@njit(cache=True, nogil=True)
def stream_key(seed: int, stream: int) -> np.uint64:
    """The key of stream ``stream`` of seed ``seed`` (both non-negative integers)."""
    base = mix64(np.uint64(seed) ^ _SEED_SALT)
    return mix64(base + np.uint64(stream) * _GOLDEN)


@njit(cache=True, nogil=True)
def stream_keys(seeds: np.ndarray, stream: int, out: np.ndarray) -> None:
    """``out[i] = stream_key(seeds[i], stream)``."""
    for i in range(seeds.shape[0]):
        out[i] = stream_key(seeds[i], stream)


@njit(cache=True, nogil=True, inline="always")
def uniform(key: np.uint64, counter: int) -> float:
    """Draw ``counter`` of the stream with this key: uniform on [0, 1), 53 bits."""
    bits = mix64(key + (np.uint64(counter) + np.uint64(1)) * _GOLDEN)
    return float(bits >> np.uint64(11)) * _TWO_M53


def _ziggurat_tables(layers: int = 128, r: float = 3.442619855899, v: float = 9.91256303526217e-3):
    """Layer edges ``x[0..layers]`` and rectangle ratios ``x[i+1]/x[i]`` (Doornik 2005)."""
    x = np.empty(layers + 1)
    f = math.exp(-0.5 * r * r)
    x[0] = v / f  # the base layer's rectangle-equivalent width (it includes the tail)
    x[1] = r
    x[layers] = 0.0
    for i in range(2, layers):
        x[i] = math.sqrt(-2.0 * math.log(v / x[i - 1] + f))
        f = math.exp(-0.5 * x[i] * x[i])
    return x, x[1:] / x[:-1]


_ZIG_X, _ZIG_RATIO = _ziggurat_tables()
_ZIG_R = 3.442619855899
_LAYER_MASK = np.uint64(0x7F)


@njit(cache=True, nogil=True, inline="always")
def _unit(bits: np.uint64) -> float:
    # uniform on [0, 1) from the top 53 bits
    return float(bits >> np.uint64(11)) * _TWO_M53


@njit(cache=True, nogil=True)
def _ziggurat_slow(w0: np.uint64, layer: int, u: float) -> float:
    """The rare rejection branch of :func:`normal` (wedge or tail), exact."""
    t = 1
    while True:
        if layer == 0:  # tail beyond R: Marsaglia's exponential rejection
            while True:
                a = 1.0 - _unit(mix64(w0 + np.uint64(t) * _GOLDEN))
                b = 1.0 - _unit(mix64(w0 + np.uint64(t + 1) * _GOLDEN))
                t += 2
                xt = math.log(a) / _ZIG_R
                yt = math.log(b)
                if -2.0 * yt >= xt * xt:
                    return xt - _ZIG_R if u < 0.0 else _ZIG_R - xt
        x = u * _ZIG_X[layer]
        f0 = math.exp(-0.5 * (_ZIG_X[layer] * _ZIG_X[layer] - x * x))
        f1 = math.exp(-0.5 * (_ZIG_X[layer + 1] * _ZIG_X[layer + 1] - x * x))
        if f1 + _unit(mix64(w0 + np.uint64(t) * _GOLDEN)) * (f0 - f1) < 1.0:
            return x
        w = mix64(w0 + np.uint64(t + 1) * _GOLDEN)
        t += 2
        layer = int(w & _LAYER_MASK)
        u = 2.0 * _unit(w) - 1.0
        if abs(u) < _ZIG_RATIO[layer]:
            return u * _ZIG_X[layer]


@njit(cache=True, nogil=True, inline="always")
def normal(key: np.uint64, counter: int) -> float:
    """Standard normal draw ``counter`` of the stream with this key (ziggurat)."""
    w0 = mix64(key + (np.uint64(counter) + np.uint64(1)) * _GOLDEN)
    layer = int(w0 & _LAYER_MASK)
    u = 2.0 * _unit(w0) - 1.0
    if abs(u) < _ZIG_RATIO[layer]:
        return u * _ZIG_X[layer]
    return _ziggurat_slow(w0, layer, u)
