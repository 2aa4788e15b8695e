"""Campaigns: many seeded headless missions and sweeps on the Python API (``docs/campaigns.md``).

``spec.py`` reads a spec and expands it into runs; ``run.py`` simulates one run into a row;
``worlds.py`` puts swept world values over a world file; ``execute.py`` sends runs to Dask
(local processes or a cluster), keeps each row as it comes and writes the results;
``report.py`` writes ``report.html``; ``command.py`` is ``amsim campaign``.
"""
