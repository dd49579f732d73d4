"""``python -m lmisafe.checking.schema``: regenerate the shipped certificate schema."""

from lmisafe.checking.schema import CERTIFICATE_SCHEMA, build_certificate_schema, schema_text

CERTIFICATE_SCHEMA.write_text(schema_text(build_certificate_schema()), encoding="utf-8")
print(f"wrote {CERTIFICATE_SCHEMA}")
