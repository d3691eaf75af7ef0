"""Seeds: one run seed, one independent stream per scene / object / trial.

Streams are derived with ``numpy.random.SeedSequence`` from the run seed and a
stable key (a scene index, or a string such as an object id hashed with BLAKE2), so
scene ``i`` gets the same numbers whichever shard or rerun produces it.
"""

from __future__ import annotations

import hashlib

import numpy as np


def key_to_int(key: str) -> int:
    """A stable 64-bit integer for a string key (independent of PYTHONHASHSEED)."""
    return int.from_bytes(hashlib.blake2b(key.encode("utf-8"), digest_size=8).digest(), "little")


def derive_seed_sequence(run_seed: int, *keys: int | str) -> np.random.SeedSequence:
    """The SeedSequence of stream ``keys`` under ``run_seed``."""
    entropy = [int(run_seed)] + [k if isinstance(k, int) else key_to_int(k) for k in keys]
    return np.random.SeedSequence(entropy)


def derive_rng(run_seed: int, *keys: int | str) -> np.random.Generator:
    """A Generator for stream ``keys`` under ``run_seed`` (e.g. ``derive_rng(seed, "scene", 7)``)."""
    return np.random.default_rng(derive_seed_sequence(run_seed, *keys))


def derive_int_seed(run_seed: int, *keys: int | str) -> int:
    """A 32-bit integer seed for stream ``keys`` (for APIs that take an int)."""
    return int(derive_seed_sequence(run_seed, *keys).generate_state(1, dtype=np.uint32)[0])
