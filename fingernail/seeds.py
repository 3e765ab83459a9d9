"""Reproducible randomness: every seed derives from the study seed and the session id.

``numpy.random.SeedSequence(entropy=study_seed, spawn_key=key(session, purpose))`` with a
key from SHA-256 of the names (not Python's salted ``hash``), so seeds are stable across
runs, processes and machines, and independent between sessions and between purposes.
"""

from __future__ import annotations

import hashlib

import numpy as np


def name_key(*names: str) -> tuple[int, ...]:
    """Four 32-bit words from SHA-256 of the ``|``-joined names."""
    digest = hashlib.sha256("|".join(names).encode("utf-8")).digest()
    return tuple(int.from_bytes(digest[i:i + 4], "little") for i in range(0, 16, 4))


def derive_seed(study_seed: int, *names: str) -> np.random.SeedSequence:
    """Seed for ``names`` (e.g. ``"S03/index_white", "select_training"``) in a study."""
    return np.random.SeedSequence(entropy=int(study_seed), spawn_key=name_key(*names))


def derive_rng(study_seed: int, *names: str) -> np.random.Generator:
    """A ``numpy.random.Generator`` seeded by :func:`derive_seed`."""
    return np.random.default_rng(derive_seed(study_seed, *names))
