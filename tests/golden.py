"""The verdicts and numbers of every bundled problem and example certificate (issue 14).

``python tests/golden.py`` writes ``tests/data/golden.json`` from the code as it is;
``tests/test_golden.py`` recomputes the same record and compares, so a refactor that changes a
verdict or a number (beyond the stated tolerance) fails.  Recorded: for each bundled problem
under a few variants (the file as written, the exact formulation, feasibility), the design
status, P, p, K and the float check's per-condition status; for each example certificate,
the float and exact verify status and per-condition status.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "data" / "golden.json"
VARIANTS: dict[str, list[str]] = {
    "as-written": [],
    "exact": ["design.formulation=exact"],
    "feasibility": ["design.objective=feasibility"],
}


def _report(rep: Any) -> dict[str, Any]:
    return {"status": rep.status, "conditions": [[r.name, r.status] for r in rep.results]}


def record() -> dict[str, Any]:
    import lmisafe

    out: dict[str, Any] = {"designs": {}, "certificates": {}}
    for f in sorted((ROOT / "problems").glob("*.yaml")):
        for tag, overrides in VARIANTS.items():
            key = f"{f.name}:{tag}"
            try:
                prob = lmisafe.load_problem(f, overrides=overrides)
            except lmisafe.InputError as e:
                out["designs"][key] = {"status": "bad-input", "message": str(e)}
                continue
            res = lmisafe.design(prob)
            entry: dict[str, Any] = {"status": res.status}
            if res.certificate is not None:
                c = res.certificate
                entry["method"] = c["method"]
                entry["P"] = c["barrier"].get("P")
                entry["p"] = c["barrier"].get("p")
                entry["K"] = c["controller"].get("K", c["controller"].get("F_pieces"))
                entry["h"] = c["problem"]["initial"]["h"]
                entry["check"] = _report(lmisafe.verify_certificate(c))
            out["designs"][key] = entry
    for f in sorted((ROOT / "examples").glob("*.json")):
        cert = lmisafe.read_certificate(f)
        out["certificates"][f.name] = {
            "float": _report(lmisafe.verify_certificate(cert)),
            "exact": _report(lmisafe.verify_certificate(cert, exact=True)),
        }
    return out


if __name__ == "__main__":
    data = record()
    GOLDEN.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    print(f"wrote {GOLDEN} ({len(data['designs'])} designs, {len(data['certificates'])} certs)")
    sys.exit(0)
