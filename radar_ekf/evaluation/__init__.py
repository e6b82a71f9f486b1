"""How good an estimate is, as pure functions of estimates, truth and phases: convergence,
errors, consistency and detector rates (``metrics``), a run's phases (``phases``), track loss
(``track_loss``), the posterior Cramer-Rao bounds (``bounds``, and clutter's information
reduction, ``clutter_bound``), and their sums over runs in bounded memory (``reduction``)."""
