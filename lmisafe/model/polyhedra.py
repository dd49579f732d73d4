"""Polyhedral initial and safe sets: boxes, half-spaces and polytopes (issue 27).

Engineers write safety limits per state (|theta| <= 0.35 rad, |x| <= 1 m) and initial sets as
boxes or lists of points; the barrier B = E(W^-1, 1) (p = 1, exact formulation) is a centred
ellipsoid, and both containments stay exact (lossless) for these kinds:

* **Safe faces.**  For a half-space {x : f'x <= g} with g > 0 (0 inside, as a centred barrier
  needs), the support function of B is h_B(f) = max_{x in B} f'x = sqrt(f'Wf), so

      B ⊆ {f'x <= g}  <=>  f'Wf <= g^2,

  linear in W; B is symmetric, so this is also B ⊆ {|f'x| <= g}.  A box |x_k| <= b_k is the
  faces e_k with g = b_k: e_k'We_k = W_kk <= b_k^2.  In the P-coordinates verify reads
  (B = E(P, p)): f'P^-1 f p <= g^2 <=> [[P, p f], [p f', p g^2]] ⪰ 0 (Schur complement on
  P > 0; no inverse, exact in rationals).
* **Initial polytope.**  I(1) = conv{v_j}, I(h) = sqrt(h) I(1) (h scales every kind of initial
  set alike, as E(H, h) = sqrt(h) E(H, 1)).  A convex B contains a polytope iff it contains
  its vertices, and sqrt(h) v in E(W^-1, 1) iff h v'W^-1 v <= 1 iff W - h v v' ⪰ 0 (Schur),
  linear in (W, h): the same shape as the ellipsoid's W - h H^-1 ⪰ 0, so max-h stays one SDP.
  In P-coordinates: p - h v'Pv >= 0.  A box has 2^n vertices; B is centred, so -v is
  covered with v and one of each +- pair is kept: 2^(n-1) conditions, refused beyond
  :data:`MAX_BOX_STATES` states (2^(n-1) blocks of order n: write the ellipsoid, or list
  the vertices that matter, instead).

What stays an ellipsoid, and why.  Several consumers need *an* ellipsoid for a set: the choice
of balanced coordinates, the read-out's semi-axes, a starting point of the sampling of a
boundary.  Each polytope therefore carries an *enclosing* ellipsoid (``outer``), used only
there: for a box E(diag(1/(n b_k^2)), 1) (its corners on the boundary), for listed vertices
E(M^-1 / lambda, 1) with M = sum_j v_j v_j' and lambda = max_j v_j'M^-1 v_j (every vertex
inside, the farthest on the boundary), and for a safe set of half-spaces only the box that
bounds the slabs |F x| <= g (a linear program per state; an unbounded set is refused).  No
condition is ever stated on an enclosing ellipsoid: the certificate's claims are about the
sets as written.

References
----------
S. Boyd et al., *Linear Matrix Inequalities in System and Control Theory*, SIAM 1994,
sec. 5.2 (ellipsoids: containment of points, support function); T. Hu and Z. Lin, *Control
Systems with Actuator Saturation*, Birkhauser 2001, ch. 2 (polytopic initial sets, the
scaling beta of X_0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from itertools import product
from typing import Any

import numpy as np

__all__ = [
    "MAX_BOX_STATES",
    "InitialPolytope",
    "SafeFaces",
    "box_faces",
    "box_points",
    "initial_from_box",
    "initial_from_vertices",
    "safe_faces",
]

#: A box initial set has 2^(n-1) conditions (one per +- pair of corners): refused above.
MAX_BOX_STATES = 12


def box_points(b: np.ndarray) -> np.ndarray:
    """The corners of the box |x_k| <= b_k, one of each +- pair (the first entry +b_1):
    2^(n-1) rows."""
    n = len(b)
    signs = [np.array((1.0, *s)) for s in product((1.0, -1.0), repeat=n - 1)]
    return np.array([s * b for s in signs], dtype=float)


def box_faces(b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F, g) of the box |x_k| <= b_k: F = I, g = b (each row stands for +- e_k)."""
    return np.eye(len(b)), np.asarray(b, dtype=float).copy()


@dataclass(frozen=True, eq=False)
class InitialPolytope:
    """I(1) = conv of the points (and of their negatives when ``symmetric``); I(h) = sqrt(h)
    I(1).

    Attributes
    ----------
    points : ndarray
        k x n: the vertices that the conditions read (for a box, one of each +- pair).
    box : ndarray or None
        The file's box (half-widths b_k > 0) when the set is a box.
    outer : ndarray
        H of an enclosing ellipsoid E(H, 1) ⊇ I(1) (module docstring), for balancing and
        display only.
    """

    points: np.ndarray
    box: np.ndarray | None
    outer: np.ndarray

    @property
    def kind(self) -> str:
        return "box" if self.box is not None else "vertices"

    def to_dict(self) -> dict[str, Any]:
        """The file's form (``box:`` or ``vertices:``)."""
        if self.box is not None:
            return {"box": self.box.tolist()}
        return {"vertices": self.points.tolist()}

    def scaled_points(self, h: float) -> np.ndarray:
        """The vertices of I(h) = sqrt(h) I(1)."""
        return math.sqrt(h) * self.points


def initial_from_box(b: np.ndarray) -> InitialPolytope:
    b = np.asarray(b, dtype=float)
    n = len(b)
    return InitialPolytope(box_points(b), b.copy(), np.diag(1.0 / (n * b**2)))


def initial_from_vertices(V: np.ndarray) -> InitialPolytope:
    """Listed vertices (k x n, spanning the state space: checked by the loader)."""
    V = np.asarray(V, dtype=float)
    M = V.T @ V
    Minv = np.linalg.inv((M + M.T) / 2)
    lev = float(max(v @ Minv @ v for v in V))
    H = Minv / lev
    return InitialPolytope(V.copy(), None, (H + H.T) / 2)


@dataclass(frozen=True, eq=False)
class SafeFaces:
    """The polyhedral part of the safe set: {x : f_k'x <= g_k for every row}, g > 0.

    Attributes
    ----------
    F, g : ndarray
        Every face (the box's rows e_k, then the half-spaces), m x n and m.
    box : ndarray or None
        The file's box, if any.
    halfspaces : tuple of ndarray or None
        The file's half-spaces (F, g), if any.
    bound : ndarray
        Half-widths of a box that contains the slabs |F x| <= g (hence every centred B
        inside the faces), for the enclosing ellipsoid.
    """

    F: np.ndarray
    g: np.ndarray
    box: np.ndarray | None
    halfspaces: tuple[np.ndarray, np.ndarray] | None
    bound: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        if self.box is not None:
            out["box"] = self.box.tolist()
        if self.halfspaces is not None:
            out["halfspaces"] = {"F": self.halfspaces[0].tolist(), "g": self.halfspaces[1].tolist()}
        return out

    def with_g(self, g: np.ndarray) -> SafeFaces:
        """The same faces with right-hand sides ``g`` (the file's box and half-spaces
        follow); the bound grows with the largest ratio, so it still holds every centred B."""
        g = np.asarray(g, dtype=float)
        nb = 0 if self.box is None else len(self.box)
        grow = max(1.0, float(np.max(g / self.g)))
        return replace(
            self,
            g=g,
            box=None if self.box is None else g[:nb].copy(),
            halfspaces=None if self.halfspaces is None else (self.halfspaces[0], g[nb:].copy()),
            bound=self.bound * grow,
        )

    def inequalities(self) -> tuple[np.ndarray, np.ndarray]:
        """The safe polytope as F_all x <= g_all: a box row stands for both of its sides
        (+- e_k), a half-space for one (``F``, ``g`` keep one row per box pair, as the
        containment of a centred B needs)."""
        nb = 0 if self.box is None else len(self.box)
        F = np.vstack([self.F, -self.F[:nb]])
        g = np.concatenate([self.g, self.g[:nb]])
        return F, g

    def volume(self) -> float:
        """The volume of the safe polytope {x : F_all x <= g_all} (bounded: the loader
        refuses faces that leave a state unbounded), by the convex hull of its vertices
        (scipy.spatial's half-space intersection from the interior point 0, g > 0)."""
        from scipy.spatial import ConvexHull, HalfspaceIntersection

        F, g = self.inequalities()
        hs = HalfspaceIntersection(np.hstack([F, -g[:, None]]), np.zeros(F.shape[1]))
        return float(ConvexHull(hs.intersections).volume)

    def outer(self) -> np.ndarray:
        """S of an enclosing ellipsoid E(S, 1) of the bounding box (display, balancing)."""
        n = len(self.bound)
        return np.diag(1.0 / (n * self.bound**2))

    def labels(self) -> list[str]:
        """A name per face: ``|x_k| <= b`` for box rows, ``f'x <= g (half-space j)``."""
        out = []
        nb = 0 if self.box is None else len(self.box)
        for k in range(len(self.g)):
            if k < nb:
                out.append(f"box |x{k + 1}| <= {self.g[k]:g}")
            else:
                out.append(f"half-space {k - nb + 1}")
        return out


def slab_bound(F: np.ndarray, g: np.ndarray) -> np.ndarray | None:
    """max |x_k| over {|F x| <= g} for each k (a linear program each), or None when the
    slabs do not bound some state."""
    from scipy.optimize import linprog

    n = F.shape[1]
    A_ub = np.vstack([F, -F])
    b_ub = np.concatenate([g, g])
    out = np.empty(n)
    for k in range(n):
        c = np.zeros(n)
        c[k] = -1.0
        res = linprog(c, A_ub=A_ub, b_ub=b_ub, bounds=[(None, None)] * n, method="highs")
        if res.status != 0 or not np.isfinite(res.fun):
            return None
        out[k] = -res.fun
    return out


def safe_faces(
    box: np.ndarray | None, halfspaces: tuple[np.ndarray, np.ndarray] | None
) -> SafeFaces | None:
    """The faces of a safe set given as a box and/or half-spaces (None if neither).  The
    bound is the box itself when given, else the slabs' bounding box; None there (an
    unbounded set) is for the loader to refuse."""
    if box is None and halfspaces is None:
        return None
    rows, rhs = [], []
    if box is not None:
        F, g = box_faces(box)
        rows.append(F)
        rhs.append(g)
    if halfspaces is not None:
        rows.append(halfspaces[0])
        rhs.append(halfspaces[1])
    F, g = np.vstack(rows), np.concatenate(rhs)
    if box is not None:
        bound = np.asarray(box, dtype=float).copy()
    else:
        found = slab_bound(F, g)
        bound = found if found is not None else np.full(F.shape[1], np.inf)
    return SafeFaces(F, g, None if box is None else np.asarray(box, float), halfspaces, bound)


def projected_polygon(points: np.ndarray, dims: tuple[int, int]) -> np.ndarray:
    """The outline (closed, counter-clockwise) of the projection of conv(points) onto the
    plane of the states ``dims``: the convex hull of the projected points."""
    from scipy.spatial import ConvexHull

    Q = np.unique(np.asarray(points, dtype=float)[:, list(dims)], axis=0)
    hull = ConvexHull(Q, qhull_options="QJ")  # joggled: projected corners repeat and align
    ring = Q[hull.vertices]
    return np.vstack([ring, ring[:1]])


def initial_outline(poly: InitialPolytope, h: float, dims: tuple[int, int]) -> np.ndarray:
    """The projected outline of I(h) (a box's corners with both signs)."""
    pts = poly.scaled_points(h)
    if poly.box is not None:
        pts = np.vstack([pts, -pts])
    return projected_polygon(pts, dims)


#: An unbounded safe polytope is drawn within this multiple of its barriers' bounding box.
CLIP = 2.0


def faces_outline(faces: SafeFaces, dims: tuple[int, int], directions: int = 72) -> np.ndarray:
    """The projected outline of {x : F x <= g} onto the plane of ``dims``: the maximizers of
    c(theta)'x over the polytope for ``directions`` directions c in that plane (a linear
    program each), whose convex hull is the projection up to the directions' resolution (the
    exact projection when every edge's normal is among them: a box's always is), within
    :data:`CLIP` times the bounding box of the barriers when the polytope is unbounded."""
    from scipy.optimize import linprog

    n = faces.F.shape[1]
    i, j = dims
    # half-spaces alone may leave the set unbounded (x1 <= 1 says nothing about x1 -> -inf):
    # drawn within twice the box that holds every centred barrier inside the faces
    F, g = faces.inequalities()
    clip = CLIP * faces.bound
    if np.all(np.isfinite(clip)):
        F = np.vstack([F, np.eye(n), -np.eye(n)])
        g = np.concatenate([g, clip, clip])
    pts = []
    for t in np.linspace(0.0, 2 * np.pi, directions, endpoint=False):
        c = np.zeros(n)
        c[i], c[j] = -np.cos(t), -np.sin(t)
        res = linprog(c, A_ub=F, b_ub=g, bounds=[(None, None)] * n, method="highs")
        if res.status == 0:
            pts.append(res.x)
    return projected_polygon(np.array(pts), dims)
