"""The paper's experiments and parameter sweeps.

Entry point: :func:`triswerve.experiments.reproduce.reproduce` (``triswerve reproduce``).
Modules: :mod:`~.settings` (sweep sizes), :mod:`~.arcs` (Table-1 test arcs),
:mod:`~.tasks` (one run as a picklable task), :mod:`~.executor` (serial / processes /
Dask), :mod:`~.table1`, :mod:`~.fits`, :mod:`~.table2`, :mod:`~.tradeoff`,
:mod:`~.timing` (serial replay timing), :mod:`~.figures`, :mod:`~.report`.
"""
