"""Which of a run's items run again over real processes: a random draw whose seed comes from the items."""

from __future__ import annotations

import hashlib
import random
from collections.abc import Sequence


def draw(keys: Sequence[str], k: int) -> tuple[list[str], int]:
    """``k`` of ``keys`` at random (all of them if fewer), and the seed: taken from the keys themselves, so a
    rerun of the same study or report draws the same ones."""
    seed = int.from_bytes(hashlib.sha256("\n".join(sorted(keys)).encode()).digest()[:4], "little")
    return random.Random(seed).sample(sorted(keys), min(k, len(keys))), seed
