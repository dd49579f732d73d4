"""Start-up of two source trees in the same interleaved rounds (a script, not a test).

    .venv/bin/python bench/bench_ab_startup.py BEFORE_TREE [--rounds 5]

BEFORE_TREE is a checkout of another commit (e.g. ``git archive COMMIT | tar -x -C DIR``);
its ``lmisafe`` is put first on PYTHONPATH for the "before" commands, this tree for the
"after" ones, and both run with this venv's python against ``import numpy`` /
``import cvxpy``.  Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _timing import ROOT, interleaved, load_average, median


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before", type=Path)
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    py = sys.executable
    ex1, ex2 = ROOT / "problems" / "example1.yaml", ROOT / "problems" / "example2.yaml"

    def cmd(tree: Path, *rest: str) -> list[str]:
        return ["env", f"PYTHONPATH={tree}", py, "-m", "lmisafe", *rest]

    with tempfile.TemporaryDirectory() as tmp:
        cert = str(Path(tmp) / "example2.cert.json")
        subprocess.run(cmd(ROOT, "design", str(ex2), "-q", "-o", cert), check=True, cwd=tmp)
        cmds = {
            'python -c "import numpy"': [py, "-c", "import numpy"],
            'python -c "import cvxpy"': [py, "-c", "import cvxpy"],
        }
        for tag, tree in (("before", args.before.resolve()), ("after", ROOT)):
            cmds[f"lmisafe --help ({tag})"] = cmd(tree, "--help")
            cmds[f"lmisafe verify ({tag})"] = cmd(tree, "verify", cert, "-q")
            cmds[f"lmisafe verify --exact ({tag})"] = cmd(tree, "verify", cert, "--exact", "-q")
            cmds[f"lmisafe design example1 ({tag})"] = cmd(tree, "design", str(ex1), "-q")
            cmds[f"lmisafe design example2 ({tag})"] = cmd(tree, "design", str(ex2), "-q")
        la = load_average()
        times = interleaved(cmds, args.rounds)
    med = {k: median(v) for k, v in times.items()}
    n, c = med['python -c "import numpy"'], med['python -c "import cvxpy"']
    print(
        f"### Start-up, before and after in the same {args.rounds} interleaved rounds "
        f"({la} before, {load_average()} after)\n"
    )
    print("| command | ms | x numpy import | x cvxpy import |\n|---|---|---|---|")
    for k, v in med.items():
        print(f"| {k} | {v * 1e3:.0f} | {v / n:.2f} | {v / c:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
