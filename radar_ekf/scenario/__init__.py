"""The first stage: scenario files. ``schema`` (the pydantic models), ``yaml_safe`` (YAML read
as plain data), ``overrides`` (dotted paths and ``--set``), ``problems`` (one-line descriptions
of what is wrong), ``loading`` (all of it put together: ``load_scenario``,
``load_track_config``, ``check_scenario_file``). Knows no filter, no result and no CLI."""
