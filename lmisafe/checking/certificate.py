"""The certificate: a schema-versioned JSON document that embeds its problem.

:class:`Certificate` is the one builder and the one reader: the pipeline builds one with
:meth:`Certificate.build`, ``verify``, ``simulate``, ``plot``, ``report`` and ``compare`` read
it through its typed accessors (every missing key, wrong shape or non-finite number is an
:class:`~lmisafe.errors.InputError` naming the file and the field), and it writes itself
atomically (:meth:`Certificate.write`).  Its JSON form, :attr:`Certificate.document`, is what
``lmisafe.design(...).certificate`` returns and what the published schema
(:mod:`lmisafe.checking.schema`, generated from :data:`SECTIONS` and the method registry)
describes.

Keys (version 1): ``format`` ("lmisafe-certificate"), ``version``, ``method``, ``objective``,
``formulation``, ``problem`` (the YAML problem's shape, vertices explicit), ``controller.K``,
``barrier`` (``P``, ``p``; more for some methods), ``multipliers`` (``G``, ``T``, ``sigma1``,
``sigma2``...), ``variables`` (the solver's W, Y, Z, R), ``margins`` (per condition, in
P-coordinates, from the independent check), ``solver_margins`` (per LMI, in the solver's
W-coordinates), ``solver`` (name, status, times, attempts), ``lmisafe_version``.
Numbers are plain JSON floats (lists of lists for matrices), readable from MATLAB or Julia.

Files are written atomically: a unique temporary file in the target directory, flushed and
fsynced, then renamed over the target, so a reader never sees half a certificate and two
writers never share a temporary file.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, BinaryIO

import numpy as np

from lmisafe.errors import InputError, require_mapping

if TYPE_CHECKING:
    from lmisafe.model.problem import Problem

__all__ = [
    "FORMAT",
    "SECTIONS",
    "VERSION",
    "Certificate",
    "atomic_write",
    "atomic_write_text",
    "certificate_to_json",
    "check_header",
    "check_output_dir",
    "jsonable",
    "read_certificate",
    "special_kind",
]

FORMAT = "lmisafe-certificate"
VERSION = 1

#: The top-level keys of a version-1 certificate, in the order they are written, and what
#: each holds (the published schema's descriptions come from here).  ``format``, ``version``,
#: ``method`` and ``problem`` are required; a method's fields (registry) say which of
#: ``controller``, ``barrier``, ``multipliers`` it needs.
SECTIONS: dict[str, str] = {
    "status": "what design concluded (feasible; `design --json` prints it first, as on "
    "failure), informational: verify decides",
    "format": "the constant 'lmisafe-certificate'",
    "version": "the format version (1)",
    "kind": "feasibility (absent: a barrier certificate) or infeasibility (a Farkas proof "
    "that the method's LMIs have no solution for this problem)",
    "lmisafe_version": "the lmisafe that wrote it (informational)",
    "method": "the registered method whose conditions the certificate satisfies",
    "objective": "the design objective (informational)",
    "formulation": "paper or exact: which conditions apply (absent: paper)",
    "margin": "the margin every strict LMI was imposed with (informational)",
    "problem": "the problem it is a certificate for, vertices explicit",
    "controller": "the gain K",
    "gain_radius": "r: every gain K + dK with |dK_ij| <= r is certified by the same numbers "
    "(checked by verify; lmisafe.checking.gain_radius), and the claim in words",
    "rounding": "design.gain_digits: the digits K was rounded to, the unrounded K and what "
    "the rounding cost in the objective, informational",
    "barrier": "the barrier matrix and level (P, p; P_vertices, V for Theorem 3)",
    "multipliers": "the S-procedure and sector multipliers the conditions read",
    "variables": "the solver's variables (W, Y, Z, R...), informational",
    "disturbance": "the disturbance multipliers the conditions read (kappa: energy; lambda "
    "and nu: amplitude) and the program's fixed scalar (rho: energy), issue 29",
    "op1": "OP1 (21) details (Theorem 3), informational",
    "scaling": "the balanced coordinates x = T x~, u = D u~ the solver worked in and where "
    "design.margin applied (T, D, the rule), informational",
    "search": "the search that chose h or sigma1, informational",
    "max_h": "max-h: the rounds, each balanced at the previous answer, and whether the h is "
    "the largest the LMIs certify or a verified lower bound (the bounded retry), "
    "informational",
    "solver_margins": "each LMI's smallest eigenvalue in the solver's coordinates",
    "solver": "the solver, its status, times and every attempt, informational",
    "margins": "the independent check's per-condition margins (P-coordinates)",
    "readout": "bounds over the barrier in the problem's units (lmisafe.checking.readout), "
    "informational",
    "farkas": "infeasibility certificates: the program (plain or with its bounds), the box "
    "radius, one dual per named constraint, the claim",
}
REQUIRED = ("format", "version", "method", "problem")


def jsonable(x: Any) -> Any:
    """numpy arrays and scalars -> plain lists and floats (recursively)."""
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [jsonable(v) for v in x]
    if isinstance(x, np.bool_ | bool):
        return bool(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.floating | float):
        return float(x)
    return x


def certificate_to_json(cert: dict[str, Any]) -> str:
    """The certificate as JSON text (refuses NaN or infinity: they are not JSON)."""
    return json.dumps(jsonable(cert), indent=2, allow_nan=False) + "\n"


#: The longest file name (bytes) most file systems take.
NAME_MAX = 255


def special_kind(path: Path, *, follow: bool = False) -> str | None:
    """What a path is when it is not a regular file or a directory (``a FIFO``, ``a
    symbolic link``, ``a character device``...), or None (regular, directory, or absent).

    ``follow``: judge what a symbolic link points to (for reading); otherwise a link is
    itself special (a target to write to).
    """
    import stat

    try:
        st = os.stat(path) if follow else os.lstat(path)
    except OSError:
        return None
    mode = st.st_mode
    for test, name in (
        (stat.S_ISLNK, "a symbolic link"),
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return name
    return None


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically: see :func:`atomic_write`."""
    data = text.encode("utf-8")
    atomic_write(path, lambda fh: fh.write(data))


def check_output_dir(path: str | os.PathLike[str], option: str = "--out") -> Path:
    """The directory an output file goes to, checked *before* any work is done.

    InputError (exit 2, naming ``option``) for an empty path, a path that is a directory, a
    missing or unwritable parent directory.
    """
    if not str(path).strip():
        raise InputError("", field=option, expected="a file path", found="an empty path")
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")

    def fail(expected: str, found: str) -> InputError:
        return InputError("", source=str(path), field=option, expected=expected, found=found)

    if len(target.name.encode("utf-8", "surrogateescape")) > NAME_MAX:
        raise fail(f"a file name of at most {NAME_MAX} bytes", f"{len(target.name)} characters")
    if target.is_dir():
        raise fail("a file path", "a directory")
    kind = special_kind(target)
    if kind is not None:  # replacing it by a regular file (or writing through it) would be
        raise fail("a regular file or a new path", kind)  # a surprise either way: refused
    if not directory.is_dir():
        raise fail("a path in an existing directory", f"no directory {directory}")
    if not os.access(directory, os.W_OK | os.X_OK):
        raise fail("a writable directory", f"no write permission on {directory}")
    return directory


def atomic_write(path: str | os.PathLike[str], write: Callable[[BinaryIO], object]) -> None:
    """Write a file atomically: ``write(fh)`` fills a unique temporary file in the target's
    directory, which is flushed, fsynced, given the usual permissions (0666 less the umask;
    ``mkstemp`` creates 0600) and renamed over ``path``.  On any error the temporary file is
    removed and ``path`` is untouched.
    """
    import contextlib
    import tempfile  # here: reading a certificate (verify) should not pay for it

    target = Path(path)
    directory = check_output_dir(target)
    try:
        prefix = f".{target.name[:200]}."  # + 8 random + ".tmp": within NAME_MAX
        fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=".tmp", dir=directory)
    except OSError as e:
        raise InputError(
            "", source=str(path), field="--out", expected="a writable file", found=e.strerror
        ) from None
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        mask = os.umask(0o022)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)
        os.replace(tmp, target)
    except BaseException as e:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(e, OSError):  # a full disk (ENOSPC), an I/O error: the old file stays
            raise InputError(
                "the file was not written (an existing file is unchanged)",
                source=str(path),
                field="--out",
                expected="space and permission to write",
                found=e.strerror or type(e).__name__,
            ) from None
        raise


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """JSON objects with a repeated key are ambiguous (parsers differ on which one wins)."""
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise ValueError(f"duplicate key {k!r}")
        out[k] = v
    return out


def _reject_constant(name: str) -> float:
    raise ValueError(f"non-finite number {name}")


class _InexactLiteral(ValueError):
    """A JSON number that float64 does not hold exactly as the decimal it spells."""


def _float_literal(text: str) -> float:
    """A JSON number literal as float64, refused unless the rational it spells is the
    rational verify reads for that float (its shortest decimal, ``repr``): a literal with
    more digits than float64 holds (``p`` written with 40 digits) would otherwise be
    "proved" for a number that is not in the file."""
    from fractions import Fraction

    x = float(text)
    if math.isfinite(x) and Fraction(text) != Fraction(repr(x)):
        shown = text if len(text) <= 40 else text[:37] + "..."
        raise _InexactLiteral(shown)
    return x


def read_certificate(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a certificate file as a JSON mapping; structural checks only.

    Raises
    ------
    InputError
        Missing file, not JSON (or truncated), NaN/Infinity, not a mapping, wrong ``format``
        or unsupported ``version``.
    """
    src = str(path)
    p = Path(path)
    try:
        kind = special_kind(p, follow=True)
        if kind is not None:
            raise InputError(f"expected a regular file but found {kind}", source=src)
        if p.stat().st_size > 64 * 1024 * 1024:
            raise InputError("certificate file over 64 MiB", source=src)
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("file not found", source=src) from None
    except IsADirectoryError:
        raise InputError("is a directory, expected a certificate file", source=src) from None
    except UnicodeDecodeError:
        raise InputError(
            "expected UTF-8 JSON text but found undecodable bytes", source=src
        ) from None
    except OSError as e:
        raise InputError(f"cannot read the file ({e.strerror})", source=src) from None
    return parse_certificate(text, src)


def parse_certificate(text: str, source: str = "<certificate>") -> dict[str, Any]:
    """Parse certificate JSON text (see :func:`read_certificate`)."""
    try:
        data = json.loads(
            text,
            parse_constant=_reject_constant,
            parse_float=_float_literal,
            object_pairs_hook=_unique_keys,
        )
    except _InexactLiteral as e:
        raise InputError(
            "lmisafe reads every number as the float64 it rounds to, and verifies that "
            "float's shortest decimal exactly",
            source=source,
            expected="numbers with at most 17 significant digits (or any that float64 "
            "holds as written)",
            found=str(e),
        ) from None
    except json.JSONDecodeError as e:
        raise InputError(
            f"not valid JSON at line {e.lineno}, column {e.colno}: {e.msg}", source=source
        ) from None
    except ValueError as e:
        expected = "unique keys" if "duplicate key" in str(e) else "finite numbers"
        raise InputError(f"{e}; expected {expected}", source=source) from None
    except RecursionError:
        raise InputError("JSON nested too deeply", source=source) from None
    require_mapping(data, source, "(top level)", expected="a JSON object")
    check_header(data, source)
    return data


def check_header(data: dict[str, Any], source: str = "<certificate>") -> None:
    """Raise InputError unless ``data`` declares this format and a supported version."""
    if data.get("format") != FORMAT:
        raise InputError(
            "", source=source, field="format", expected=repr(FORMAT), found=repr(data.get("format"))
        )
    version = data.get("version")
    if isinstance(version, bool) or not isinstance(version, int) or version != VERSION:
        raise InputError(
            "",
            source=source,
            field="version",
            expected=f"{VERSION} (supported versions: {VERSION})",
            found=repr(data.get("version")),
        )


# --------------------------------------------------------------------------- typed reads


def lookup(cert: Mapping[str, Any], path: str, source: str) -> Any:
    """The value at a dotted ``path`` (InputError naming it when missing)."""
    node: Any = cert
    for part in path.split("."):
        if not isinstance(node, Mapping) or part not in node:
            raise InputError(
                "", source=source, field=path, expected="a value", found="nothing (missing key)"
            )
        node = node[part]
    return node


def number(x: Any, source: str, path: str) -> float:
    """A finite JSON number as float (InputError naming ``path`` otherwise)."""
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, bool) or not isinstance(x, int | float):
        raise InputError(
            "", source=source, field=path, expected="a finite number", found=repr(x)[:40]
        )
    try:
        v = float(x)
    except OverflowError:
        v = math.inf
    if not math.isfinite(v):
        raise InputError(
            "", source=source, field=path, expected="a finite number", found=repr(x)[:40]
        )
    return v


def matrix(x: Any, shape: tuple[int, int], source: str, path: str) -> np.ndarray:
    """A list of rows of the given shape, finite entries, as a float array."""
    if isinstance(x, np.ndarray):
        x = x.tolist()
    if (
        not isinstance(x, list)
        or len(x) != shape[0]
        or not all(isinstance(r, list) and len(r) == shape[1] for r in x)
    ):
        found = f"{type(x).__name__}, not a list of lists"
        if isinstance(x, list) and all(isinstance(r, list) for r in x):
            found = f"{len(x)} rows of lengths {sorted({len(r) for r in x})}"
        raise InputError(
            "", source=source, field=path, expected=f"a matrix of shape {shape}", found=found
        )
    return np.array(
        [
            [number(v, source, f"{path}[{i}][{j}]") for j, v in enumerate(r)]
            for i, r in enumerate(x)
        ],
        dtype=float,
    )


def check_symmetric(M: np.ndarray, source: str, path: str) -> None:
    """InputError unless ``M`` is exactly symmetric as stored."""
    bad = np.argwhere(M != M.T)
    if bad.size:
        i, j = (int(k) for k in bad[0])
        raise InputError(
            "",
            source=source,
            field=path,
            expected="a symmetric matrix",
            found=f"[{i}][{j}] = {M[i, j]!r} but [{j}][{i}] = {M[j, i]!r}",
        )


@dataclass(frozen=True)
class Certificate:
    """A certificate document with its typed reader and its writer.

    Attributes
    ----------
    document : dict
        The JSON document (plain types: lists of rows for matrices), keys as in
        :data:`SECTIONS`.
    source : str
        Where it came from (the file), named in every error message.
    """

    document: dict[str, Any]
    source: str = "<certificate>"

    # -- reading ----------------------------------------------------------------------
    @classmethod
    def read(cls, path: str | os.PathLike[str]) -> Certificate:
        """Read and structurally check a certificate file (:func:`read_certificate`)."""
        return cls(read_certificate(path), str(path))

    @classmethod
    def parse(cls, text: str, source: str = "<certificate>") -> Certificate:
        """Parse certificate JSON text (:func:`parse_certificate`)."""
        return cls(parse_certificate(text, source), source)

    @classmethod
    def of(cls, data: Mapping[str, Any], source: str = "<certificate>") -> Certificate:
        """A parsed mapping (e.g. ``design(...).certificate``), its header checked."""
        require_mapping(data, source, "(top level)")
        check_header(dict(data), source)
        return cls(dict(data), source)

    # -- building and writing ---------------------------------------------------------
    @classmethod
    def build(
        cls,
        *,
        method: str,
        objective: str,
        formulation: str,
        margin: float,
        problem: Mapping[str, Any],
        sections: Mapping[str, Any],
        lmisafe_version: str,
    ) -> Certificate:
        """The certificate of a solved design: header, the embedded problem (the YAML
        shape, :meth:`~lmisafe.model.problem.Problem.to_dict`) and the method's sections
        (numpy arrays become lists)."""
        doc: dict[str, Any] = {
            "format": FORMAT,
            "version": VERSION,
            "lmisafe_version": lmisafe_version,
            "method": method,
            "objective": objective,
            "formulation": formulation,
            "margin": margin,
            "problem": jsonable(dict(problem)),
        }
        for key, value in sections.items():
            if key not in SECTIONS or key in REQUIRED:
                raise ValueError(f"not a certificate section: {key!r}")
            doc[key] = jsonable(value)
        return cls(doc, "candidate")

    def with_sections(self, **sections: Any) -> Certificate:
        """A copy with top-level sections added or replaced (e.g. ``margins``, ``search``)."""
        bad = [k for k in sections if k not in SECTIONS or k in REQUIRED]
        if bad:
            raise ValueError(f"not a certificate section: {bad}")
        return Certificate({**self.document, **jsonable(sections)}, self.source)

    def to_json(self) -> str:
        """The JSON text (:func:`certificate_to_json`)."""
        return certificate_to_json(self.document)

    def write(self, path: str | os.PathLike[str]) -> None:
        """Write the file atomically (:func:`atomic_write_text`)."""
        atomic_write_text(path, self.to_json())

    # -- typed access -----------------------------------------------------------------
    def lookup(self, path: str) -> Any:
        """The value at a dotted path (InputError naming the file and the field)."""
        return lookup(self.document, path, self.source)

    def number(self, path: str) -> float:
        """A finite number at ``path``."""
        return number(self.lookup(path), self.source, path)

    def matrix(self, path: str, shape: tuple[int, int]) -> np.ndarray:
        """A matrix of ``shape`` at ``path``."""
        return matrix(self.lookup(path), shape, self.source, path)

    def section(self, name: str) -> Mapping[str, Any]:
        """A top-level section as a mapping (empty when absent; InputError if not a mapping)."""
        value = self.document.get(name)
        if value is None:
            return {}
        require_mapping(value, self.source, name)
        return value

    @property
    def method(self) -> str:
        """The certificate's method name (InputError unless a string)."""
        name = self.document.get("method")
        if not isinstance(name, str):
            raise InputError(
                "", source=self.source, field="method", expected="a method name", found=repr(name)
            )
        return name

    @property
    def kind(self) -> str:
        """``feasibility`` (a barrier certificate) or ``infeasibility`` (a Farkas proof)."""
        kind = self.document.get("kind", "feasibility")
        if kind not in ("feasibility", "infeasibility"):
            raise InputError(
                "",
                source=self.source,
                field="kind",
                expected="feasibility or infeasibility",
                found=repr(kind),
            )
        return str(kind)

    @property
    def objective(self) -> str:
        return str(self.document.get("objective", ""))

    @property
    def formulation(self) -> str:
        """``paper`` or ``exact``: the top-level key, else the embedded problem's
        ``design.formulation``, else ``paper`` (one place is enough for a hand-written one)."""
        if "formulation" in self.document:
            return str(self.document["formulation"])
        problem = self.document.get("problem")
        design = problem.get("design") if isinstance(problem, Mapping) else None
        stated = design.get("formulation") if isinstance(design, Mapping) else None
        return str(stated) if stated not in (None, "auto") else "paper"

    def embedded_problem(self, method: str | None = None) -> Problem:
        """The embedded problem, validated for ``method`` (the certificate's own when it
        names one; ``None``: the default method for the problem, as ``simulate`` reads any
        certificate).  The problem's own ``design.method``, if stated, must agree."""
        from lmisafe.methods.loading import problem_from_dict

        raw = self.lookup("problem")
        require_mapping(raw, self.source, "problem")
        design = raw.get("design")
        if design is None:
            design = {}
        require_mapping(design, self.source, "problem.design")
        data = dict(raw)
        if design.get("formulation") in (None, "auto"):  # the certificate's (default paper)
            design = {**design, "formulation": self.formulation}
        data["design"] = design
        if method is not None:
            stated = design.get("method")
            if stated not in (None, "auto", method):
                raise InputError(
                    "",
                    source=self.source,
                    field="problem.design.method",
                    expected=f"{method!r} (the certificate's method) or nothing",
                    found=repr(stated),
                )
            data["design"] = {**design, "method": method}
        return problem_from_dict(data, source=f"{self.source}: problem")

    def barrier_measures(self) -> dict[str, float]:
        """Size of the barrier set B = E(P, p), comparable across formulations.

        Returns ``trace_W`` (trace P^-1, the paper's objective), ``trace_B`` =
        trace (P/p)^-1, ``logdet_B`` = log det (P/p)^-1, ``h`` (the initial level) and
        ``volume_ratio`` = vol(B) / vol(S) (:meth:`lmisafe.model.problem.Problem.safe_volume`).
        For a loop with controller states, B's projection on the plant's states,
        E((W_11)^-1, p) (the sets' space; independent of the controller's coordinates).
        """
        from lmisafe.model.sets import volume

        P = np.asarray(self.lookup("barrier.P"), dtype=float)
        p = self.number("barrier.p")
        W = np.linalg.inv(P)
        W = (W + W.T) / 2
        n = self.embedded_problem().n_set
        if n < W.shape[0]:  # a loop (lmisafe.model.loop): B's projection on the plant's states
            W = W[:n, :n]
            P = np.linalg.inv(W)
        _sign, logdet = np.linalg.slogdet(p * W)
        return {
            "trace_W": float(np.trace(W)),
            "trace_B": float(p * np.trace(W)),
            "logdet_B": float(logdet),
            "h": self.number("problem.initial.h"),
            "volume_ratio": volume(P, p) / self.embedded_problem().safe_volume(),
        }
