"""The words of a JSON Schema refusal (loader.schema_problem), without the offending value itself.

jsonschema's own messages repeat the whole instance (`'xxxx...' is too long`): a 400 kB task
expression made a 400 kB error line. These name the rule and describe the value by its kind and
an excerpt (reader.short).
"""

from __future__ import annotations

from .reader import describe, short


def schema_message(error) -> str:
    """A short message for a jsonschema ValidationError: the rule broken and an excerpt of the value."""
    rule, want, value = error.validator, error.validator_value, error.instance
    if rule == "maxLength":
        return f"must be at most {want} characters, got {len(value)} ({short(value)})"
    if rule == "minLength":
        return f"must be at least {want} characters, got {len(value)}"
    if rule == "maxItems":
        return f"must have at most {want} entries, got {len(value)}"
    if rule == "minItems":
        return f"must have at least {want} entries, got {len(value)}"
    if rule == "type":
        return f"must be of type {want}, got {describe(value)}"
    if rule == "enum":
        return f"must be one of {', '.join(map(str, want))}; got {_got(value)}"
    if rule == "const":
        return f"must be {want!r}, got {_got(value)}"
    if rule == "pattern":
        return f"must match {want}, got {_got(value)}"
    if rule in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"):
        op = {"minimum": ">=", "maximum": "<=", "exclusiveMinimum": ">", "exclusiveMaximum": "<"}[rule]
        return f"must be {op} {want}, got {_got(value)}"
    if rule == "required":
        missing = [k for k in want if isinstance(value, dict) and k not in value]
        return f"is missing the required key {short(missing[0]) if missing else short(want)}"
    if rule == "additionalProperties":
        extra = [k for k in value if k not in error.schema.get("properties", {})] if isinstance(value, dict) else []
        return f"unknown key {short(str(extra[0])) if extra else '?'}"
    return f"breaks the schema's {rule!r} rule, got {describe(value)}"


def _got(value) -> str:
    return short(value) if isinstance(value, str) else describe(value)
