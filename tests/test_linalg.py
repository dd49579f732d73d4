"""linalg.py: the rigorous float bounds decide matrices whose rows live on different scales."""

from __future__ import annotations

import numpy as np
import pytest

from lmisafe.linalg import (
    exact_pd,
    float_min_eig,
    float_min_eig_equilibrated,
    to_bounded,
    to_fractions,
)


@pytest.mark.parametrize("c", [1e6, 1e8, 1e-8])
def test_equilibration_decides_what_the_plain_bound_cannot(c):
    """E A E with A = [[2, 1], [1, 2]] (eigenvalues 1, 3) and E = diag(c, 1/c): positive
    definite (a congruence), but its smallest eigenvalue is ~1/c^2 next to entries ~c^2."""
    E = np.diag([c, 1 / c])
    M = E @ np.array([[2.0, 1.0], [1.0, 2.0]]) @ E
    lam, bound = float_min_eig(to_bounded(M))
    assert not lam > bound  # the a priori bound of the unscaled matrix cannot decide
    lam_e, bound_e = float_min_eig_equilibrated(to_bounded(M))
    assert lam_e > bound_e > 0
    assert exact_pd(to_fractions(M))[0]  # the exact oracle agrees


def test_equilibration_keeps_indefinite_indefinite():
    E = np.diag([1e7, 1e-7])
    M = E @ np.array([[1.0, 2.0], [2.0, 1.0]]) @ E  # eigenvalues -1, 3: indefinite
    lam_e, bound_e = float_min_eig_equilibrated(to_bounded(M))
    assert lam_e < -bound_e
    assert not exact_pd(to_fractions(M))[0]


def test_routh_hurwitz_agrees_with_eigenvalues_and_decides_the_marginal_cases():
    """Oracle: numpy's eigenvalues, on random matrices whose spectral abscissa is not within
    1e-9 of zero; and exactly on the imaginary axis, where only the exact test can decide."""
    from lmisafe.linalg import exact_charpoly, routh_hurwitz

    rng = np.random.default_rng(3)
    for _ in range(200):
        n = int(rng.integers(1, 7))
        A = rng.standard_normal((n, n)).round(3) - rng.uniform(0, 1.5) * np.eye(n)
        abscissa = float(np.linalg.eigvals(A).real.max())
        if abs(abscissa) < 1e-9:
            continue
        assert routh_hurwitz(exact_charpoly(to_fractions(A))) == (abscissa < 0)
    for marginal in ([[0.0, 1.0], [0.0, -1.0]], [[0.0, 1.0], [-1.0, 0.0]], [[0.0]]):
        assert not routh_hurwitz(exact_charpoly(to_fractions(np.array(marginal))))
    assert routh_hurwitz(exact_charpoly(to_fractions(np.array([[-1e-12]]))))


def test_flint_and_fraction_backends_agree(monkeypatch):
    """The exact mode's two implementations (python-flint in C, fractions.Fraction in
    Python) give the same verdicts and pivots: random symmetric rational matrices, definite
    and not, and products."""
    from fractions import Fraction

    from lmisafe.linalg import matmul

    rng = np.random.default_rng(5)
    for _ in range(40):
        n = int(rng.integers(2, 8))
        A = rng.integers(-9, 10, (n, n))
        M = A @ A.T + int(rng.integers(-3, 4)) * np.eye(n, dtype=int)
        Mq = np.array([[Fraction(int(x), 7) for x in row] for row in M], dtype=object)
        X = np.array([[Fraction(int(x), 3) for x in row] for row in A], dtype=object)
        monkeypatch.delenv("LMISAFE_EXACT_BACKEND", raising=False)
        fast = exact_pd(Mq), matmul(X, X.T)
        monkeypatch.setenv("LMISAFE_EXACT_BACKEND", "fraction")
        slow = exact_pd(Mq), matmul(X, X.T)
        assert fast[0][0] == slow[0][0]  # the verdict
        # the smallest pivot: exact, or (proved definite in ball arithmetic) its midpoint,
        # within 2^-100 relative of the exact one -- the same float for display
        assert abs(fast[0][1] - slow[0][1]) <= abs(slow[0][1]) * Fraction(1, 2**100)
        assert float(fast[0][1]) == float(slow[0][1])
        assert (fast[1] == slow[1]).all()


@pytest.mark.parametrize("name", ["example1.yaml", "example2.yaml", "example2-theorem3.yaml"])
def test_exact_verify_is_the_same_with_either_backend(monkeypatch, name):
    import lmisafe

    res = lmisafe.design(lmisafe.load_problem(f"problems/{name}"))
    assert res.certificate is not None
    monkeypatch.delenv("LMISAFE_EXACT_BACKEND", raising=False)
    fast = lmisafe.verify_certificate(res.certificate, exact=True)
    monkeypatch.setenv("LMISAFE_EXACT_BACKEND", "fraction")
    slow = lmisafe.verify_certificate(res.certificate, exact=True)
    assert fast.valid and slow.valid
    assert [(r.name, r.status, r.pivot) for r in fast.results] == [
        (r.name, r.status, r.pivot) for r in slow.results
    ]


def test_ball_arithmetic_defers_to_the_exact_lu_when_undecided():
    """A definite matrix whose second pivot (1e-60) is far below the balls' 128-bit radius:
    the ball LDL^T cannot decide, the exact LU proves it; the singular neighbour is refused."""
    from fractions import Fraction

    import flint

    from lmisafe.linalg import _ball_ldl_pd

    tiny = Fraction(1, 10**60)
    M = np.array([[Fraction(1), Fraction(1)], [Fraction(1), 1 + tiny]], dtype=object)
    Mq = flint.fmpq_mat(2, 2, [flint.fmpq(x.numerator, x.denominator) for x in M.flat])
    assert _ball_ldl_pd(flint, Mq) is None
    assert exact_pd(M) == (True, tiny)
    S = np.array([[Fraction(1), Fraction(1)], [Fraction(1), Fraction(1)]], dtype=object)
    assert exact_pd(S)[0] is False
    big = np.array([[Fraction(2), Fraction(1)], [Fraction(1), Fraction(2)]], dtype=object)
    Bq = flint.fmpq_mat(2, 2, [flint.fmpq(x.numerator, x.denominator) for x in big.flat])
    assert _ball_ldl_pd(flint, Bq) == Fraction(3, 2)  # exact here: the balls are points
