"""Execute the tutorials (jupytext sources ``docs/tutorials/*.py``) as notebooks.

Each source is read by jupytext, executed by nbclient on an ipykernel in a fresh kernel whose
working directory is ``--out`` (what a tutorial writes lands there), and written beside it as
``NAME.ipynb`` with its outputs, with its closing figure as ``NAME.png``.  A cell that raises
stops the run (exit 1); so does a tutorial whose last code cell shows no figure.  Prints each
tutorial's wall time and the total (``make tutorials``; CI runs it).  With ``--markdown DIR``
each executed notebook is also written as a Markdown page with its figures, for the
documentation site (``make docs`` puts them in ``docs/tutorials/executed/``, not committed).
"""

from __future__ import annotations

import argparse
import base64
import os
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: The tutorials, in reading order (docs/tutorials.md).
TUTORIALS = ("paper_examples", "own_plant", "study")


def run(name: str, out: Path, markdown: Path | None = None) -> float:
    import jupytext
    import nbformat
    from nbclient import NotebookClient

    nb = jupytext.read(HERE / f"{name}.py")
    start = time.perf_counter()
    client = NotebookClient(
        nb, kernel_name="python3", timeout=None, resources={"metadata": {"path": str(out)}}
    )
    client.execute()
    seconds = time.perf_counter() - start
    nbformat.write(nb, out / f"{name}.ipynb")
    if markdown is not None:
        to_markdown(nb, name, markdown)
    code = [c for c in nb.cells if c.cell_type == "code"]
    images = [
        o["data"]["image/png"]
        for o in code[-1].get("outputs", [])
        if "image/png" in o.get("data", {})
    ]
    if not images:
        raise SystemExit(f"{name}: the last code cell shows no figure")
    (out / f"{name}.png").write_bytes(base64.b64decode(images[-1]))
    return seconds


def to_markdown(nb: object, name: str, folder: Path) -> None:
    """The executed notebook as a Markdown page for the documentation site: markdown cells as
    they are, code cells as ``python`` blocks, text outputs as ``text`` blocks, figures as
    PNG files beside the page."""
    parts: list[str] = []
    figure = 0
    for cell in nb.cells:  # type: ignore[attr-defined]
        if cell.cell_type == "markdown":
            parts.append(cell.source)
            continue
        if cell.cell_type != "code" or not cell.source.strip():
            continue
        parts.append("```python\n" + cell.source.rstrip() + "\n```")
        for o in cell.get("outputs", []):
            data = o.get("data", {})
            if "image/png" in data:
                figure += 1
                png = f"{name}-{figure}.png"
                (folder / png).write_bytes(base64.b64decode(data["image/png"]))
                parts.append(f"![{name}, figure {figure}]({png})")
            elif o.get("output_type") == "stream":
                parts.append("```text\n" + "".join(o["text"]).rstrip() + "\n```")
            elif "text/plain" in data:
                parts.append("```text\n" + "".join(data["text/plain"]).rstrip() + "\n```")
    source = f"Executed from `docs/tutorials/{name}.py` by `make tutorials`."
    (folder / f"{name}.md").write_text("\n\n".join(parts) + "\n\n---\n\n" + source + "\n")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("build/tutorials"))
    ap.add_argument(
        "--markdown", type=Path, default=None, help="Also write NAME.md pages here (make docs)."
    )
    ap.add_argument("names", nargs="*", default=list(TUTORIALS))
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    if args.markdown is not None:
        args.markdown.mkdir(parents=True, exist_ok=True)
    # the kernel inherits the environment: figures inline whatever MPLBACKEND the caller set
    os.environ["MPLBACKEND"] = "module://matplotlib_inline.backend_inline"
    total = 0.0
    for name in args.names:
        try:
            seconds = run(name, args.out.resolve(), args.markdown)
        except Exception as e:  # nbclient's CellExecutionError carries the traceback
            print(f"{name}: failed\n{e}", file=sys.stderr)
            return 1
        total += seconds
        print(f"{name}: {seconds:.1f} s -> {args.out / name}.ipynb, {name}.png")
    print(f"tutorials: {len(args.names)} executed in {total:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
