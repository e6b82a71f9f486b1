"""The first stage: scenario files. ``schema`` (the pydantic models), ``loading`` (safe YAML,
overrides, validation), ``paths`` (dotted paths and ``--set``), ``problems`` (one-line
descriptions of what is wrong). Knows no filter, no result and no CLI."""
