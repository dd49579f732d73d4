"""The paper's figures: I, S, the barrier(s) B, the slab D_u and closed-loop trajectories.

Draws in the state plane (Figures 1-5 of the paper): the initial set I = E(H, h) (10), the
safe set S = E(S, s) (11), the barrier B = E(P, p) (12) of each certificate given (overlaying
Theorem 4 with objective feasibility and OP2 (28), as in Figures 1 and 4, labels the OP2 one
B_Opt), the lines |(K - G)_(j) x| = mu_0(j) bounding D_u (8), and trajectories of the saturated
closed loop (4)-(5) from points on the boundary of B (Figures 2, 3 and 5).  For a Theorem 3
certificate (``barrier.P_vertices``), each E(P_i, p) and the OP1 (21) ellipse E(V, p).

With n_x > 2 the figure shows the projection onto two chosen coordinates: the projection of
E(M, m) is the ellipse of the corresponding 2x2 block of M^-1 (:func:`lmisafe.sets.projection`),
and trajectories are projected likewise.  D_u is drawn only where it is a slab of the plane
(rows of K - G vanishing off the chosen coordinates); otherwise its projection is the whole
plane and the legend says so.

matplotlib with the non-interactive Agg backend; this module is imported only by the ``plot``
command.  The figure is written atomically (temporary file in the target directory + rename).

References
----------
M. J. Lacerda and F. A. Silva, "Safe control design for uncertain linear systems under input
saturation using Lyapunov barrier functions", Figures 1-5, eqs. (8), (10)-(12), (21), (28).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from lmisafe.errors import InputError
from lmisafe.methods import REGISTRY
from lmisafe.model.polyhedra import faces_outline, initial_outline
from lmisafe.model.sets import ellipse_2d, projection
from lmisafe.studies.simulate import sample_trajectories
from lmisafe.studies.trajectories import ClosedLoop

__all__ = ["FORMATS", "figure_format", "parse_dims", "plot_certificates", "plot_sweep"]

FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}
OBJECTIVE_NAMES = {
    "max-trace": "max trace W (OP2, (28))",
    "max-logdet": "max log det W",
    "max-h": "largest h",
    "feasibility": "feasibility",
}
COLORS = ["tab:blue", "tab:orange", "tab:purple", "tab:brown", "tab:cyan", "tab:olive"]
ZOOMS = ("auto", "B", "S")
ASPECTS = ("auto", "equal", "free")
#: ``aspect: auto`` is ``equal`` unless the two axes' ranges differ by more than this.
ASPECT_RATIO = 3.0
#: ``zoom: auto`` zooms to the barriers when S is this many times larger in an axis.
ZOOM_RATIO = 4.0


def figure_format(out: Path, option: str) -> str:
    """The figure format of a file name (its suffix), or exit 2 naming ``option``."""
    fmt = FORMATS.get(out.suffix.lower())
    if fmt is None:
        raise InputError(
            "",
            source=str(out),
            field=option,
            expected="a file name ending in " + ", ".join(FORMATS),
            found=repr(out.suffix or "no suffix"),
        )
    return fmt


def parse_dims(text: str, n_x: int) -> tuple[int, int]:
    """``"i,j"`` (1-based state indices, distinct, <= n_x) -> 0-based (i-1, j-1)."""
    parts = [p.strip() for p in str(text).split(",")]
    try:
        i, j = (int(p) for p in parts)
    except ValueError:
        raise InputError(
            "", field="--dims", expected="two state indices 'i,j' (1-based)", found=repr(text)
        ) from None
    if n_x < 2:
        raise InputError("", field="--dims", expected="a problem with n_x >= 2", found=f"{n_x}")
    if i == j or not (1 <= i <= n_x and 1 <= j <= n_x):
        raise InputError(
            "",
            field="--dims",
            expected=f"two distinct indices in 1..{n_x}",
            found=repr(text),
        )
    return i - 1, j - 1


def _plane(M: np.ndarray, m: float, dims: tuple[int, int]) -> np.ndarray:
    """Boundary points of E(M, m) in the plane of ``dims`` (its projection when n > 2)."""
    if M.shape[0] == 2 and dims == (0, 1):
        return ellipse_2d(M, m)
    Q, q = projection(M, m, dims)
    return ellipse_2d(Q, q)


def _draw_lifted_sets(
    ax: Any,
    pr: Any,
    dims: tuple[int, int],
    extent: list[np.ndarray],
    safe_extent: list[np.ndarray],
    *,
    inner: bool = True,
    outer: bool = True,
    h_label: str = "",
    color: str = "tab:green",
) -> None:
    """I x {0} and S x R^{n_c} in a plane with a controller state on an axis: I (the
    controller starts at rest) is the segment, or the plant-axis interval, of the
    projection of the degenerate ellipsoid with inverse shape diag(h H^-1, 0) (a polytope
    I: its vertices' range on the plant axis); an ellipsoidal S is the strip
    |x_k| <= sqrt(s (S^-1)_kk) of the plant axis k, and faces are not drawn (said in the
    legend)."""
    n, N = pr.n_set, pr.n_x
    t = np.linspace(0.0, 2 * np.pi, 181)
    if pr.initial_polytope is None:
        Q = np.zeros((N, N))
        Q[:n, :n] = pr.h * np.linalg.inv(pr.H)
        lam, V = np.linalg.eigh(Q[np.ix_(dims, dims)])
        L = V @ np.diag(np.sqrt(np.clip(lam, 0.0, None)))
        pts = (L @ np.vstack([np.cos(t), np.sin(t)])).T
    else:
        pts = np.zeros((2, 2))
        for a, d in enumerate(dims):
            if d < n:
                vals = np.sqrt(pr.h) * np.array([v[d] for v in pr.initial_polytope.points])
                if pr.initial_polytope.box is not None:
                    vals = np.concatenate([vals, -vals])
                pts[:, a] = [vals.min(), vals.max()]
    if inner:
        extent.append(pts)
        lab = r"$\mathcal{I}$ × {xc = 0}" + h_label
        ax.plot(pts[:, 0], pts[:, 1], color=color, lw=2.0, label=lab)
    plant = [a for a, d in enumerate(dims) if d < n]
    if not outer:
        return
    if pr.S_given and plant:
        a = plant[0]
        w = float(np.sqrt(pr.s * np.linalg.inv(pr.S)[dims[a], dims[a]]))
        line = ax.axvline if a == 0 else ax.axhline
        line(w, color="black", lw=2.0, label=r"$\mathcal{S}$ × R (its plant axis)")
        line(-w, color="black", lw=2.0)
        edge = np.zeros((2, 2))
        edge[:, a] = [-w, w]
        safe_extent.append(edge)
    if pr.safe_faces is not None:
        ax.plot([], [], color="black", ls="--", label="faces of S: not drawn with xc on an axis")


def _draw_hull(
    ax: Any,
    Ws: Sequence[np.ndarray],
    dims: tuple[int, int],
    color: str,
    name: str | None,
    what: str,
    extent: list[np.ndarray],
    thin: bool = False,
) -> None:
    """B = co{E(W_k^-1, 1)} in the plane (the projection of a hull is the hull of the
    projected pieces, E(W_k[dims]^-1, 1)), and its pieces faintly (``thin``: the hull
    only, thin, labelled once when ``name`` is not None: hull-vertex's B(α) at a vertex)."""
    from lmisafe.model.hull_sets import hull_outline_2d

    idx = np.ix_(dims, dims)
    planar = [np.asarray(W, dtype=float)[idx] for W in Ws]
    if not thin:
        for k, Wk in enumerate(planar):
            pts = ellipse_2d(np.linalg.inv(Wk), 1.0)
            label = f"pieces E(W_k⁻¹, 1), k = 1..{len(planar)}" if k == 0 else None
            ax.plot(pts[:, 0], pts[:, 1], color=color, lw=0.7, ls=":", alpha=0.6, label=label)
    pts = hull_outline_2d(planar)
    extent.append(pts)
    label = None if name is None else f"{name} = co{{E(W_k⁻¹, 1)}}: {what}"
    ax.plot(pts[:, 0], pts[:, 1], color=color, lw=0.9 if thin else 2.0, label=label)


def _label_method(loop: ClosedLoop) -> str:
    known = REGISTRY.get(loop.method) if loop.method else None
    name = known.label if known is not None else (loop.method or "certificate")
    if loop.W_pieces is not None:  # how many pieces, as a number (not the paper's "J")
        name += f" (J = {len(loop.W_pieces)})"
    obj = OBJECTIVE_NAMES.get(loop.objective, loop.objective)
    return f"{name}, {obj}" if obj else name


def _default_title(loops: Sequence[ClosedLoop], projected: bool, dims: tuple[int, int]) -> str:
    names = list(dict.fromkeys(lp.problem.name for lp in loops))
    hs = list(dict.fromkeys(lp.problem.h for lp in loops))
    head = ", ".join(names) + (f" (h = {hs[0]:g})" if len(hs) == 1 else "")
    body = " vs ".join(dict.fromkeys(_label_method(lp) for lp in loops))
    title = f"{head}: {body}"
    if projected:
        st = loops[0].problem.states
        title += f"\nprojection onto ({st[dims[0]].name}, {st[dims[1]].name})"
    return title


def _save(fig: object, out: Path, fmt: str) -> None:
    from lmisafe.checking.certificate import atomic_write

    atomic_write(out, lambda fh: fig.savefig(fh, format=fmt, dpi=150, bbox_inches="tight"))  # type: ignore[attr-defined]


def plot_certificates(
    loops: Sequence[ClosedLoop],
    out: str | os.PathLike[str],
    *,
    trajectories: int = 0,
    dims: tuple[int, int] = (0, 1),
    title: str | None = None,
    t_final: float = 20.0,
    seed: int = 0,
    zoom: str = "auto",
    aspect: str = "auto",
    witness: tuple[np.ndarray, str] | None = None,
    kernel: tuple[np.ndarray, str] | None = None,
) -> dict[str, Any]:
    """Draw the sets of one or more certificates (and trajectories) into ``out``.

    Parameters
    ----------
    loops : sequence of ClosedLoop
        From :func:`lmisafe.studies.trajectories.closed_loop_from_certificate`; one n_x.
    out : path
        ``.png``, ``.svg`` or ``.pdf`` (the format follows the suffix).
    trajectories : int
        Number of trajectories of each certificate's closed loop, from random points on the
        boundary of its B with α random on the unit simplex.
    dims : (int, int)
        0-based state indices shown (a projection when n_x > 2).
    zoom : {"auto", "B", "S"}
        The axes' extent: the barriers and I (``B``), everything including S (``S``), or
        ``auto``: ``B`` when S is more than :data:`ZOOM_RATIO` times larger in either axis
        (S would make B a dot), else ``S``.
    witness : (ndarray, str), optional
        A replayed witness of ``lmisafe bound`` (its states, len(t) x n_x) and its label:
        drawn with its start on ∂I(h_up) (``plot --witness``).
    kernel : (ndarray, str), optional
        The viability kernel's outline (points x 2, two states) of ``bound --any-controller``
        and its label (``plot --kernel``): the largest set any controller keeps in S.
    aspect : {"auto", "equal", "free"}
        ``equal`` (the paper's figures: circles look round), ``free`` (each axis fills the
        figure: projections on coordinates of very different scales, which ``equal`` draws
        as slivers) or ``auto``: ``equal`` unless the ranges differ by more than
        :data:`ASPECT_RATIO`.

    Returns
    -------
    dict
        What was drawn: file, format, title, legend labels, axis limits, trajectory count.

    Raises
    ------
    InputError
        Unknown suffix, missing directory, mixed state dimensions, bad ``dims`` (exit 2).
    """
    out = Path(out)
    fmt = figure_format(out, "--out")
    from lmisafe.checking.certificate import check_output_dir
    from lmisafe.studies.simulate import check_run_options

    check_output_dir(out)
    if trajectories:
        check_run_options(trajectories, t_final, seed)
    elif isinstance(trajectories, bool) or not isinstance(trajectories, int) or trajectories < 0:
        raise InputError(
            "", field="--trajectories", expected="an integer >= 0", found=repr(trajectories)
        )
    if not loops:
        raise InputError("", field="CERT", expected="at least one certificate", found="none")
    n_x = loops[0].problem.n_x
    if any(lp.problem.n_x != n_x for lp in loops):
        raise InputError(
            "",
            field="CERT",
            expected="certificates with the same number of states",
            found=", ".join(str(lp.problem.n_x) for lp in loops),
        )
    if trajectories < 0:
        raise InputError("", field="--trajectories", expected="N >= 0", found=str(trajectories))
    if n_x < 2 or not (0 <= dims[0] < n_x and 0 <= dims[1] < n_x) or dims[0] == dims[1]:
        raise InputError(
            "", field="--dims", expected=f"two distinct indices in 1..{n_x}", found=str(dims)
        )
    for value, fld, options in ((zoom, "--zoom", ZOOMS), (aspect, "--aspect", ASPECTS)):
        if value not in options:
            raise InputError(
                "", field=fld, expected="one of " + ", ".join(options), found=repr(value)
            )
    projected = n_x > 2

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 6.0))
    extent: list[np.ndarray] = []  # the barriers and I
    safe_extent: list[np.ndarray] = []  # S
    i0, j0 = dims
    pre = "proj. " if projected else ""

    def ellipse(M: np.ndarray, m: float, *, safe: bool = False, **kw: object) -> None:
        pts = _plane(M, m, dims)
        (safe_extent if safe else extent).append(pts)
        ax.plot(pts[:, 0], pts[:, 1], **kw)  # type: ignore[arg-type]

    # I and S: one of each distinct set among the certificates.
    seen_i: list[tuple[bytes, float]] = []
    seen_s: list[tuple[bytes, float]] = []

    def outline(pts: np.ndarray, *, safe: bool = False, **kw: object) -> None:
        (safe_extent if safe else extent).append(pts)
        ax.plot(pts[:, 0], pts[:, 1], **kw)  # type: ignore[arg-type]

    distinct_i = len({(lp.problem.H.tobytes(), lp.problem.h) for lp in loops})
    for k_i, lp in enumerate(loops):
        pr = lp.problem
        if max(dims) >= pr.n_set:  # a controller state on an axis (lmisafe.model.loop)
            key = (pr.H.tobytes(), pr.h)
            several = len({lq.problem.h for lq in loops}) > 1
            _draw_lifted_sets(
                ax,
                pr,
                dims,
                extent,
                safe_extent,
                inner=key not in seen_i,
                outer=not seen_s,
                h_label=f", h = {pr.h:g}" if several else "",
                color=COLORS[len(seen_i) % len(COLORS)] if several else "tab:green",
            )
            seen_i.append(key)
            seen_s.append((pr.S.tobytes(), pr.s))
            continue
        key_i = (pr.H.tobytes(), pr.h)
        # one initial set: green; several (e.g. each certificate's largest h): each in its
        # certificate's colour, dashed, so that they can be told apart (issue 31)
        i_style: dict[str, Any] = (
            {"color": "tab:green", "lw": 2.0}
            if distinct_i == 1
            else {"color": COLORS[k_i % len(COLORS)], "lw": 1.6, "ls": "--"}
        )
        if key_i not in seen_i:
            seen_i.append(key_i)
            poly = pr.initial_polytope
            what = "E(H, h)" if poly is None else f"√h {poly.kind}"
            lab = rf"{pre}$\mathcal{{I}}$ = {what}"
            if len({lq.problem.h for lq in loops}) > 1:
                lab += f", h = {pr.h:g}"
            if poly is None:
                ellipse(pr.H, pr.h, label=lab, **i_style)
            else:
                outline(initial_outline(poly, pr.h, dims), label=lab, **i_style)
        key_s = (pr.S.tobytes(), pr.s)
        if key_s not in seen_s:
            seen_s.append(key_s)
            if pr.S_given:
                ellipse(
                    pr.S,
                    pr.s,
                    safe=True,
                    color="black",
                    lw=2.0,
                    label=rf"{pre}$\mathcal{{S}}$ = E(S, s)",
                )
            if pr.safe_faces is not None:
                word = "∩ faces" if pr.S_given else "= faces"
                outline(
                    faces_outline(pr.safe_faces, dims),
                    safe=True,
                    color="black",
                    lw=2.0,
                    ls="--" if pr.S_given else "-",
                    label=rf"{pre}$\mathcal{{S}}$ {word}",
                )

    multi = len(loops) > 1
    traj_pts: list[np.ndarray] = []
    for k, lp in enumerate(loops):
        color = COLORS[k % len(COLORS)]
        sub = r"_{Opt}" if multi and lp.objective == "max-trace" else ""
        what = _label_method(lp)
        if lp.P is not None:
            ellipse(
                lp.P,
                lp.p,
                color=color,
                lw=2.0,
                label=rf"{pre}$\mathcal{{B}}{sub}$ = E(P, p): {what}",
            )
        elif lp.W_pieces is not None and all(isinstance(W, np.ndarray) for W in lp.W_pieces):
            _draw_hull(ax, lp.W_pieces, dims, color, f"{pre}$\\mathcal{{B}}{sub}$", what, extent)
        elif lp.W_pieces is not None:  # hull-vertex: B(α) at every vertex, thin
            for i in range(lp.problem.N):
                n_v = lp.problem.N
                name = f"{pre}$\\mathcal{{B}}(e_i)$, i = 1..{n_v}" if i == 0 else None
                Wi = lp.hull_pieces(lp.vertex_alpha(i))
                _draw_hull(ax, Wi, dims, color, name, what, extent, thin=True)
        else:
            assert lp.P_vertices is not None
            for i, Pi in enumerate(lp.P_vertices):
                ellipse(
                    Pi,
                    lp.p,
                    color=color,
                    lw=0.9,
                    ls=":",
                    label=f"{pre}E(P_i, p), i = 1..{len(lp.P_vertices)}: {what}"
                    if i == 0
                    else None,
                )
            if lp.V is not None:
                ellipse(lp.V, lp.p, color=color, lw=2.2, label=f"{pre}E(V, p): OP1 (21)")
        if trajectories:
            for n, (_a, tr) in enumerate(
                sample_trajectories(lp, trajectories, t_final, seed=seed + k)
            ):
                xy = tr.x[:, [i0, j0]]
                traj_pts.append(xy)
                ax.plot(
                    xy[:, 0],
                    xy[:, 1],
                    color="tab:red" if not multi else color,
                    lw=0.8,
                    alpha=0.85,
                    label=(
                        f"trajectories from ∂B{' (α random)' if lp.problem.N > 1 else ''}"
                        if n == 0
                        else None
                    ),
                )
                ax.plot(xy[0, 0], xy[0, 1], "o", color="tab:red", ms=2.5)

    if kernel is not None:
        kx = np.vstack([kernel[0], kernel[0][:1]])
        extent.append(kx)
        ax.fill(kx[:, 0], kx[:, 1], color="tab:olive", alpha=0.15, lw=0)
        ax.plot(kx[:, 0], kx[:, 1], color="tab:olive", lw=1.4, label=kernel[1])

    if witness is not None:
        wx = witness[0][:, [i0, j0]]
        wx = wx[np.isfinite(wx).all(axis=1)]
        traj_pts.append(wx)
        ax.plot(wx[:, 0], wx[:, 1], color="tab:purple", lw=1.6, label=witness[1])
        ax.plot(wx[0, 0], wx[0, 1], "o", color="tab:purple", ms=4)

    # Limits from the sets (trajectories widen them at most to twice that size); S only
    # when it is not so large that B would be a dot (zoom).
    pts = np.concatenate(extent)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    spts = np.concatenate(safe_extent) if safe_extent else pts  # S not drawn (xc axes)
    s_lo, s_hi = spts.min(axis=0), spts.max(axis=0)
    zoomed = zoom == "B" or (zoom == "auto" and bool(np.any(s_hi - s_lo > ZOOM_RATIO * (hi - lo))))
    if not zoomed:
        lo, hi = np.minimum(lo, s_lo), np.maximum(hi, s_hi)
    if traj_pts:
        tp = np.concatenate(traj_pts)
        tp = tp[np.isfinite(tp).all(axis=1)]
        span = hi - lo
        lo = np.maximum(np.minimum(lo, tp.min(axis=0)), lo - span / 2)
        hi = np.minimum(np.maximum(hi, tp.max(axis=0)), hi + span / 2)
    pad = 0.08 * (hi - lo)
    lo, hi = lo - pad, hi + pad

    # D_u of (8): the lines (K - G)_(j) x = ±mu_0(j) in the plane; and the linear region
    # |K_(j) x| <= mu_0(j), where no input saturates.
    hidden = False

    def slab(C: np.ndarray, mu: np.ndarray, label: str, **style: Any) -> None:
        nonlocal hidden
        first = True
        for j, row in enumerate(C):
            off = np.delete(row, [i0, j0])
            c = row[[i0, j0]]
            if off.size and np.abs(off).max() > 1e-12 * max(1.0, np.abs(row).max()):
                hidden = True
                continue
            if np.linalg.norm(c) == 0:
                continue
            for sgn in (1.0, -1.0):
                x1 = sgn * mu[j] * c / float(c @ c)
                ax.axline(
                    tuple(x1),
                    tuple(x1 + np.array([-c[1], c[0]])),
                    label=label if first else None,
                    **style,
                )
                first = False

    for k, lp in enumerate(loops):
        if lp.problem.u_max is None or lp.law is not None:
            continue  # a composite law has no linear region of its own (it follows gamma*)
        tag = f" [{_label_method(lp)}]" if multi else ""
        colour = COLORS[k % len(COLORS)] if multi else "tab:gray"
        if lp.G is not None:
            slab(
                lp.K - lp.G,
                lp.problem.u_max,
                "D_u: |(K - G)_(j) x| = μ0(j)" + tag,
                color=colour,
                ls="--",
                lw=1.0,
            )
        slab(
            lp.K,
            lp.problem.u_max,
            "linear region: |K_(j) x| = μ0(j)" + tag,
            color=colour,
            ls=":",
            lw=1.0,
        )
    if hidden:
        ax.plot([], [], " ", label="D_u: projects onto the whole plane (not drawn)")
    if zoomed:
        ax.plot([], [], " ", label=r"zoomed to the barriers ($\mathcal{S}$ extends beyond)")

    ax.plot(0, 0, "k+", ms=6)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    span = hi - lo
    equal = aspect == "equal" or (
        aspect == "auto" and max(span) <= ASPECT_RATIO * max(min(span), 1e-300)
    )
    if equal:
        ax.set_aspect("equal", adjustable="box")
    names = loops[0].problem.states
    ax.set_xlabel(names[i0].label)
    ax.set_ylabel(names[j0].label)
    ax.grid(True, lw=0.3, alpha=0.5)
    ax.set_title(
        title if title is not None else _default_title(loops, projected, dims), fontsize=10
    )
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=2, frameon=False)
    summary = {
        "file": str(out),
        "format": fmt,
        "title": ax.get_title(),
        "labels": [str(h) for h in ax.get_legend_handles_labels()[1]],
        "xlim": [float(v) for v in ax.get_xlim()],
        "ylim": [float(v) for v in ax.get_ylim()],
        "trajectories": len(traj_pts),
        "zoomed": zoomed,
        "equal_aspect": equal,
        "xlabel": ax.get_xlabel(),
        "ylabel": ax.get_ylabel(),
    }
    try:
        _save(fig, out, fmt)
    finally:
        plt.close(fig)
    return summary


def plot_sweep(result: Any, out: str | os.PathLike[str]) -> dict[str, Any]:
    """``lmisafe sweep ... --plot FILE``: the objective and the check's smallest margin
    against the swept value, each point marked by its verdict (feasible: verified;
    infeasible: proved, or implied by monotonicity; undecided / failed).

    ``result`` is a :class:`~lmisafe.studies.sweep.SweepResult` (its rows) or a
    :class:`~lmisafe.studies.sweep.BisectResult` (its probes, in value order).
    """
    out = Path(out)
    fmt = figure_format(out, "--plot")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = sorted(result.rows if hasattr(result, "rows") else result.probes, key=lambda r: r.value)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.4, 5.6), sharex=True)
    style = {
        "feasible": ("o", "tab:green", "feasible (verified)"),
        "infeasible": ("x", "tab:red", "infeasible (proved)"),
        "implied": ("x", "lightcoral", "infeasible (implied by monotonicity)"),
        "other": ("s", "goldenrod", "undecided / failed"),
    }
    groups: dict[str, list[Any]] = {k: [] for k in style}
    for r in rows:
        key = "implied" if r.implied else r.status if r.status in style else "other"
        groups[key].append(r)
    feas = groups["feasible"]
    if feas:
        top.plot([r.value for r in feas], [r.objective for r in feas], "-", color="tab:green", lw=1)
        margins = [r.min_margin for r in feas if r.min_margin and r.min_margin > 0]
        if margins:
            bottom.plot(
                [r.value for r in feas if r.min_margin and r.min_margin > 0],
                margins,
                "-",
                color="tab:green",
                lw=1,
            )
            if max(margins) > 10 * min(margins):
                bottom.set_yscale("log")
    for key, (marker, colour, label) in style.items():
        pts = groups[key]
        if not pts:
            continue
        y_top = [r.objective if r.objective is not None else np.nan for r in pts]
        if key != "feasible":  # no objective: mark on the axis
            lo = min((r.objective for r in feas), default=0.0)
            y_top = [lo] * len(pts)
        top.plot([r.value for r in pts], y_top, marker, color=colour, ls="none", label=label)
    top.ticklabel_format(axis="y", useOffset=False)
    ys = [r.objective for r in feas if r.objective is not None]
    if ys and max(ys) - min(ys) <= 1e-6 * max(abs(y) for y in ys):
        # constant up to solver noise: a full-scale axis would magnify +-1e-10 (issue 31)
        mid = (max(ys) + min(ys)) / 2
        half = 0.05 * abs(mid) if mid else 1.0
        top.set_ylim(mid - half, mid + half)
        top.text(
            0.02,
            0.05,
            f"constant: {mid:.6g} (spread {max(ys) - min(ys):.2g}, solver noise)",
            transform=top.transAxes,
            fontsize=8,
        )
    top.set_ylabel("solver objective")
    bottom.set_ylabel("smallest margin (check)")
    bottom.set_xlabel(result.param)
    top.grid(True, lw=0.3, alpha=0.5)
    bottom.grid(True, lw=0.3, alpha=0.5)
    top.legend(fontsize=8)
    top.set_title(f"sweep of {result.param} ({result.path})", fontsize=10)
    summary = {
        "file": str(out),
        "format": fmt,
        "points": {k: len(v) for k, v in groups.items()},
        "xlabel": bottom.get_xlabel(),
    }
    try:
        _save(fig, out, fmt)
    finally:
        plt.close(fig)
    return summary
