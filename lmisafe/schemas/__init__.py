"""The published JSON Schemas of lmisafe's file formats (shipped inside the package).

``certificate-v1.schema.json`` describes a version-1 certificate (the keys ``lmisafe verify``
reads; see the README).  The schema checks structure only; ``lmisafe verify`` checks shapes,
symmetry, finiteness and the conditions themselves, without needing a JSON Schema library.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

__all__ = ["CERTIFICATE_SCHEMA", "certificate_schema"]

#: Path of the certificate schema, version 1.
CERTIFICATE_SCHEMA = Path(__file__).with_name("certificate-v1.schema.json")


def certificate_schema() -> dict[str, Any]:
    """The certificate JSON Schema (version 1) as a mapping."""
    data: dict[str, Any] = json.loads(CERTIFICATE_SCHEMA.read_text(encoding="utf-8"))
    return data
