"""The published JSON Schemas of lmisafe's file formats (shipped inside the package).

``certificate-v1.schema.json`` describes a version-1 certificate (the keys ``lmisafe verify``
reads; see the README).  The schema checks structure only; ``lmisafe verify`` checks shapes,
symmetry, finiteness and the conditions themselves, without needing a JSON Schema library.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

__all__ = ["CERTIFICATE_SCHEMA", "build_certificate_schema", "certificate_schema"]

#: Path of the certificate schema, version 1.
CERTIFICATE_SCHEMA = Path(__file__).with_name("certificate-v1.schema.json")


def certificate_schema() -> dict[str, Any]:
    """The certificate JSON Schema (version 1) as a mapping."""
    data: dict[str, Any] = json.loads(CERTIFICATE_SCHEMA.read_text(encoding="utf-8"))
    return data


def build_certificate_schema() -> dict[str, Any]:
    """The schema generated from the Certificate type and the method registry (the shipped
    file must equal it).

    From :mod:`lmisafe.checking.certificate`: the header constants (``format``,
    ``version``), the required keys and every top-level key with its description
    (:data:`~lmisafe.checking.certificate.SECTIONS`).  From the registry: the ``method`` enum
    and one rule per (method, formulation) derived from each
    :class:`~lmisafe.methods.Method`'s fields, so a method cannot be added without its
    schema.  The shapes inside the sections (the problem, matrices) are kept from the shipped
    file.  Regenerate it with ``python -m lmisafe.checking.schema``.
    """
    from lmisafe.checking.certificate import FORMAT, REQUIRED, SECTIONS, VERSION
    from lmisafe.methods import REGISTRY, _load_all

    _load_all()
    schema = certificate_schema()
    shipped = schema["properties"]
    props: dict[str, Any] = {}
    for key, text in SECTIONS.items():
        props[key] = {**shipped.get(key, {"type": "object"}), "description": text}
    props["format"] = {"const": FORMAT, "description": SECTIONS["format"]}
    props["version"] = {"const": VERSION, "description": SECTIONS["version"]}
    schema["properties"] = props
    schema["required"] = list(REQUIRED)
    schema["properties"]["method"]["enum"] = sorted(REGISTRY)
    rules: list[dict[str, Any]] = []
    for name in sorted(REGISTRY):
        method = REGISTRY[name]
        for form in method.formulations:
            cond: dict[str, Any] = {
                "properties": {
                    "method": {"const": name},
                    "formulation": {"const": form},
                    "kind": {"not": {"const": "infeasibility"}},
                }
            }
            if form != "paper":  # a certificate without the key is a paper one
                cond["required"] = ["formulation"]
            sections: dict[str, list[str]] = {}
            for fld in method.fields_for(form).values():
                sec, _, key = fld.path.partition(".")
                sections.setdefault(sec, []).append(key)
            then: dict[str, Any] = {
                "required": sorted(sections),
                "properties": {sec: {"required": keys} for sec, keys in sections.items()},
            }
            if method.problem_requires:
                then["properties"]["problem"] = {"required": list(method.problem_requires)}
            rules.append({"if": cond, "then": then})
    rules.append(
        {
            "if": {"properties": {"kind": {"const": "infeasibility"}}, "required": ["kind"]},
            "then": {
                "required": ["farkas"],
                "properties": {
                    "farkas": {"type": "object", "required": ["bounded", "radius", "duals"]}
                },
            },
        }
    )
    schema["properties"]["kind"] = {
        "enum": ["feasibility", "infeasibility"],
        "description": SECTIONS["kind"],
    }
    schema["allOf"] = rules
    return schema


def schema_text(schema: dict[str, Any]) -> str:
    """The schema as the shipped file's text."""
    return json.dumps(schema, indent=2, ensure_ascii=False) + "\n"
