"""Counter-based random streams (hotcold.rng) against a plain SplitMix64 and N(0, 1)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from hotcold.rng import STREAM_FADING, STREAM_MOBILITY, normal, stream_key, stream_keys, uniform

MASK = (1 << 64) - 1
GOLDEN = 0x9E3779B97F4A7C15


def splitmix64_outputs(state: int, n: int) -> list[int]:
    """The SplitMix64 generator of Steele, Lea and Flood, written plainly."""
    out = []
    for _ in range(n):
        state = (state + GOLDEN) & MASK
        z = state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
        out.append(z ^ (z >> 31))
    return out


@pytest.mark.parametrize(("seed", "stream"), [(0, 0), (1, 1), (12345, 2), (2**62, 7)])
def test_uniforms_are_the_splitmix64_sequence_from_the_stream_key(seed: int, stream: int) -> None:
    key = int(stream_key(seed, stream)) & MASK
    want = [(z >> 11) * 2.0**-53 for z in splitmix64_outputs(key, 200)]
    got = [uniform(np.uint64(key), i) for i in range(200)]
    assert got == want


def test_stream_keys_are_distinct_and_vectorised() -> None:
    seeds = np.arange(0, 5000, dtype=np.int64)
    keys = {}
    for stream in (STREAM_MOBILITY, STREAM_FADING, STREAM_FADING + 1, STREAM_FADING + 2):
        out = np.empty(seeds.shape[0], dtype=np.uint64)
        stream_keys(seeds, stream, out)
        assert int(out[17]) == int(stream_key(17, stream))
        keys[stream] = out
    every = np.concatenate(list(keys.values()))
    assert np.unique(every).shape[0] == every.shape[0]


def test_normals_are_standard_normal() -> None:
    key = np.uint64(stream_key(3, STREAM_FADING))
    z = np.array([normal(key, i) for i in range(200_000)])
    assert stats.kstest(z, "norm").pvalue > 1e-3
    assert abs(z.mean()) < 5 * 1 / math.sqrt(z.size)
    assert abs(z.var() - 1.0) < 5 * math.sqrt(2 / z.size)
    # the tails beyond the ziggurat's base layer (R = 3.4426) are sampled too
    tail = np.mean(np.abs(z) > 3.5)
    p = 2 * stats.norm.sf(3.5)
    assert abs(tail - p) < 5 * math.sqrt(p * (1 - p) / z.size)
    assert np.abs(z).max() > 3.8


def test_streams_of_neighbouring_seeds_are_uncorrelated() -> None:
    a = np.uint64(stream_key(10, STREAM_FADING))
    b = np.uint64(stream_key(11, STREAM_FADING))
    za = np.array([normal(a, i) for i in range(50_000)])
    zb = np.array([normal(b, i) for i in range(50_000)])
    assert abs(np.corrcoef(za, zb)[0, 1]) < 5 / math.sqrt(za.size)
    # and consecutive draws of one stream are uncorrelated
    assert abs(np.corrcoef(za[:-1], za[1:])[0, 1]) < 5 / math.sqrt(za.size)
