"""JSON Schema of spec format v1 (placeholder: filled in below)."""
SCHEMA: dict = {}
