"""Machine-readable output on stdout (one JSON document), shared by every command."""

from __future__ import annotations

import sys
from typing import Any

__all__ = ["emit_json"]


def emit_json(payload: Any) -> None:
    """Write ``payload`` as JSON (numpy arrays as lists) to stdout and flush."""
    from lmisafe.checking.certificate import certificate_to_json

    sys.stdout.write(certificate_to_json(payload))
    sys.stdout.flush()
