"""Jinja2 templates of the generated files (installed as the package syncgen.templates)."""
