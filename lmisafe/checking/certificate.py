"""The certificate: a schema-versioned JSON document that embeds its problem.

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
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from lmisafe.errors import InputError, require_mapping

__all__ = [
    "FORMAT",
    "VERSION",
    "atomic_write",
    "atomic_write_text",
    "certificate_to_json",
    "check_header",
    "check_output_dir",
    "jsonable",
    "read_certificate",
]

FORMAT = "lmisafe-certificate"
VERSION = 1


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


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically: see :func:`atomic_write`."""
    data = text.encode("utf-8")
    atomic_write(path, lambda fh: fh.write(data))


def check_output_dir(path: str | os.PathLike[str]) -> Path:
    """The directory an output file goes to, checked *before* any work is done.

    InputError (exit 2) for an empty path, a path that is a directory, a missing or
    unwritable parent directory.
    """
    if not str(path).strip():
        raise InputError("", field="--out", expected="a file path", found="an empty path")
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")

    def fail(expected: str, found: str) -> InputError:
        return InputError("", source=str(path), field="--out", expected=expected, found=found)

    if target.is_dir():
        raise fail("a file path", "a directory")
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
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        mask = os.umask(0o022)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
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
        data = json.loads(text, parse_constant=_reject_constant, object_pairs_hook=_unique_keys)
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
