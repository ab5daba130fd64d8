"""The seeded noise generator of the plants and of the on-line controller's auxiliary noise.

A xorshift64* generator whose 64-bit state is kept as two float64 words (high and low 32 bits)
inside a flat state array, so that a kernel's run depends on its seed only, numba compiles it
without a global generator, and the C runtime reproduces it bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from seatbase.kernel_cache import cached_kernel


@cached_kernel()
def next_uniform(state, i):
    """Advance the xorshift64* generator kept in state[i], state[i+1]; return u in [0, 1).

    Parameters
    ----------
    state : np.ndarray
        Flat float64 state array; ``state[i]`` and ``state[i + 1]`` hold the high and low 32
        bits of the generator (updated in place).
    i : int
        Index of the high word.

    Returns
    -------
    float
        A uniform number in [0, 1) (53 bits of the scrambled state).
    """
    s = (np.uint64(state[i]) << np.uint64(32)) | np.uint64(state[i + 1])
    s ^= s >> np.uint64(12)
    s ^= s << np.uint64(25)
    s ^= s >> np.uint64(27)
    state[i] = float(s >> np.uint64(32))
    state[i + 1] = float(s & np.uint64(0xFFFFFFFF))
    r = s * np.uint64(0x2545F4914F6CDD1D)
    return float(r >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@cached_kernel()
def gaussian_pair(state, i):
    """Two independent standard normals (Marsaglia's polar method).

    Drawn from the xorshift64* kept in state[i:i+2] (no sine or cosine: half the cost of
    Box-Muller).

    Parameters
    ----------
    state : np.ndarray
        Flat float64 state array holding the generator at ``i`` (updated in place).
    i : int
        Index of the generator's high word.

    Returns
    -------
    tuple of float
        Two independent N(0, 1) samples.
    """
    while True:
        x = 2.0 * next_uniform(state, i) - 1.0
        y = 2.0 * next_uniform(state, i) - 1.0
        s = x * x + y * y
        if 0.0 < s < 1.0:
            f = math.sqrt(-2.0 * math.log(s) / s)
            return x * f, y * f
