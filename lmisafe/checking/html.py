"""Notebook display: HTML for a design result and a verification report (Jupyter calls
``_repr_html_``).  Presentation only, duck-typed on the objects it renders (so that it
imports neither the verifier nor the studies above it)."""

from __future__ import annotations

from html import escape
from typing import Any

import numpy as np

__all__ = ["design_html", "matrix_html", "report_html"]

_GOOD = {"feasible", "valid", "pass", "proved"}


def _badge(status: str) -> str:
    colour = "#1a7f37" if status in _GOOD else "#b35900"
    return f'<b style="color:{colour}">{escape(status)}</b>'


def matrix_html(M: Any, digits: int = 4) -> str:
    a = np.atleast_2d(np.asarray(M, dtype=float))
    rows = "".join("<tr>" + "".join(f"<td>{x:.{digits}g}</td>" for x in row) + "</tr>" for row in a)
    return f'<table style="display:inline-table">{rows}</table>'


def report_html(report: Any) -> str:
    """A :class:`lmisafe.checking.verify.Report`: verdict, one row per condition."""
    rows = "".join(
        f"<tr><td>{escape(r.name)}</td><td>{r.min_eig:.4g}</td><td>{_badge(str(r.status))}"
        "</td></tr>"
        for r in report.results
    )
    certified = f"<p>certified: {escape(report.certified)}</p>" if report.valid else ""
    return (
        f"<div><p>{escape(report.method)} ({escape(report.mode)}): {_badge(str(report.status))}"
        f" &mdash; {escape(report.message)}</p>"
        f"<table><tr><th>condition</th><th>min eig / value</th><th>verdict</th></tr>{rows}"
        f"</table>{certified}</div>"
    )


def design_html(result: Any) -> str:
    """A :class:`lmisafe.studies.pipeline.DesignResult`: status, K, the barrier, the
    read-out of :mod:`lmisafe.checking.readout`."""
    from lmisafe.checking.readout import try_readout

    head = (
        f"<p>{escape(result.problem.name)}: {_badge(str(result.status))} &mdash; "
        + escape(result.message)
        + "</p>"
    )
    cert = result.certificate
    if cert is None:
        return f"<div>{head}</div>"
    parts = [head, f"<p>K = {matrix_html(cert['controller']['K'])}</p>"]
    bar = cert.get("barrier") or {}
    if "P" in bar:
        parts.append(f"<p>P = {matrix_html(bar['P'])}, p = {float(bar['p']):.8g}</p>")
    ro = try_readout(cert)
    if ro is not None:
        cells = "".join(
            f"<tr><td>{escape(st['name'])}</td><td>{st['max_abs']:.4g} "
            f"{escape(st['unit'] or '')}</td><td></td></tr>"
            for st in ro.states
        ) + "".join(
            f"<tr><td>{escape(i['name'])}</td><td>{i['max_abs_Kx']:.4g} "
            f"{escape(i['unit'] or '')}</td><td>"
            + ("" if i["u_max"] is None else f"{i['u_max']:.4g}")
            + "</td></tr>"
            for i in ro.inputs
        )
        parts.append(
            f"<table><tr><th>signal</th><th>max over B</th><th>limit</th></tr>{cells}</table>"
        )
    if result.report is not None:
        parts.append(f"<p>certified: {escape(result.report.certified)}</p>")
    return "<div>" + "".join(parts) + "</div>"
