"""Randomness: one seed, named independent streams (STYLE.md practice 8).

Every stage draws from its own stream of the style's seed (`stage(seed, "roots")`), so a stage
added later does not reshuffle the roots; within a stage, `substream(parent, *key)` keys
independent children by integers (the noise of one scale, axis and parameter), so adding or
reordering variations does not reshuffle the others. Same seed, same draws, on every machine.
"""

from __future__ import annotations

import zlib

import numpy as np

Seed = int | np.random.SeedSequence | np.random.Generator

_SUBSTREAM_TAG = 0x4E4F4953  # "NOIS": keeps substreams apart from SeedSequence.spawn children


def stage(seed: int, name: str) -> np.random.SeedSequence:
    """The stream of the stage `name` under the style's seed."""
    return np.random.SeedSequence([seed, zlib.crc32(name.encode())])


def seed_sequence(seed: Seed) -> np.random.SeedSequence:
    """A SeedSequence from an int, a SeedSequence (itself) or a Generator (4 draws)."""
    if isinstance(seed, np.random.SeedSequence):
        return seed
    if isinstance(seed, np.random.Generator):
        words = seed.integers(0, 2**63 - 1, size=4, dtype=np.int64)
        return np.random.SeedSequence([int(w) for w in words])
    return np.random.SeedSequence(int(seed))


def substream(seed: Seed, *key: int) -> np.random.SeedSequence:
    """The independent stream named by `key` (non-negative ints) under `seed`."""
    root = seed_sequence(seed)
    return np.random.SeedSequence(
        entropy=root.entropy,
        spawn_key=(*root.spawn_key, _SUBSTREAM_TAG, *key),
        pool_size=root.pool_size,
    )
