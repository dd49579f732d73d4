"""Lower bound on `lmisafe design problems/example1.yaml` without cvxpy (issue 9's direct backend).

What a cvxpy-free backend could not avoid: Python, numpy, scipy.sparse, clarabel and
lmisafe's loader and verifier imports, one Clarabel solve of the program's data, the
independent check of the certificate and writing it.  The data and the certificate are
prepared first with cvxpy (`--prepare`, not timed); then time this script against
`lmisafe design` in the same loop:

    .venv/bin/python bench/bench_nocvx_bound.py --prepare
    for i in 1 2 3 4 5; do
      /usr/bin/time -f %e .venv/bin/python bench/bench_nocvx_bound.py
      /usr/bin/time -f %e .venv/bin/lmisafe design problems/example1.yaml -o /tmp/ex1c.json --quiet
    done
"""

import json
import pickle
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EX1 = ROOT / "problems" / "example1.yaml"
DATA, CERT = Path("/tmp/lmisafe_ex1_data.pkl"), Path("/tmp/lmisafe_ex1.cert.json")


def prepare() -> None:
    import cvxpy as cp
    import cvxpy.settings as s
    from cvxpy.reductions.solvers.conic_solvers.conic_solver import ConicSolver

    import lmisafe
    from lmisafe.checking.certificate import certificate_to_json
    from lmisafe.studies.pipeline import build_formulation

    pr = lmisafe.load_problem(EX1)
    data = build_formulation(pr).cvx_problem(False, "clarabel").get_problem_data(cp.CLARABEL)[0]
    d = data[ConicSolver.DIMS]
    blob = {"A": data[s.A], "b": data[s.B], "c": data[s.C], "nonneg": d.nonneg, "psd": list(d.psd)}
    DATA.write_bytes(pickle.dumps(blob))
    res = lmisafe.design(pr)
    CERT.write_text(certificate_to_json(res.certificate))


def main() -> None:
    import clarabel
    import scipy.sparse as sp

    from lmisafe.checking.verify import verify_certificate
    from lmisafe.methods.loading import load_problem

    load_problem(EX1)
    d = pickle.loads(DATA.read_bytes())
    cones = [clarabel.NonnegativeConeT(d["nonneg"])]
    cones += [clarabel.PSDTriangleConeT(k) for k in d["psd"]]
    st = clarabel.DefaultSettings()
    st.verbose = False
    n = d["c"].size
    r = clarabel.DefaultSolver(
        sp.csc_matrix((n, n)), d["c"], sp.csc_matrix(d["A"]), d["b"], cones, st
    )
    r.solve()
    cert = json.loads(CERT.read_text())
    assert verify_certificate(cert).valid
    Path("/tmp/lmisafe_ex1b.cert.json").write_text(json.dumps(cert))


if __name__ == "__main__":
    prepare() if "--prepare" in sys.argv else main()
