"""Figures, by family (``run``, ``monte_carlo``, ``sweep``, ``compare``; shared ``style``).
The only package that imports matplotlib, always with the Agg backend (set here, before any
figure module imports pyplot). Each function takes the tables a command wrote, so a figure
can be redrawn from the CSV files alone."""

import matplotlib

matplotlib.use("Agg")
