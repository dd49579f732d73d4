"""studies: see docs/architecture.md."""
