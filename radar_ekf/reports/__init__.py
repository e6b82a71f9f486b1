"""Reports: one module per results-folder kind (``run``, ``monte_carlo``, ``compare``,
``sweep``, ``track``) writing tables, JSON and Markdown atomically, and ``plots/`` drawing the
figures from those tables. Nothing here computes an estimate."""
