"""The filter stage: ``base`` (the setup a filter starts from and the track it returns, shared
by both engines), ``reference/`` (filterpy: the reference engine) and ``fast/`` (numba: the
same algorithms compiled over many runs). Knows no files, no results folder and no CLI."""
