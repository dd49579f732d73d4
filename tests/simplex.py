"""Points of the simplex at which the tests check a certificate independently."""

from __future__ import annotations

import numpy as np


def sample_alphas(N: int, rng: np.random.Generator, random: int = 40) -> list[np.ndarray]:
    """The vertices, three points on every edge and ``random`` Dirichlet points."""
    eye = np.eye(N)
    out = list(eye)
    for i in range(N):
        for j in range(i + 1, N):
            out += [t * eye[i] + (1 - t) * eye[j] for t in (0.25, 0.5, 0.75)]
    out += list(rng.dirichlet(np.ones(N), size=random))
    return out
