"""Experiments: one run (``single``), a Monte Carlo batch (``monte_carlo``), a comparison of
named filters (``filter_choice``, ``compare``, ``scoring``), a sweep of scenario overrides
(``sweep_plan``, ``sweep``), and where independent units of work run (``executors``). They
return results in memory; writing them is the reports' job."""
