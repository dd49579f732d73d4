"""solving: see docs/architecture.md."""
