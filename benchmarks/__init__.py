"""The speed benchmarks, each a script with a ``main``: ``python benchmarks/<name>.py``,
``python -m benchmarks.<name>`` or its console script ``impedance-<name>`` (underscores as
hyphens, pyproject's ``[project.scripts]``)."""
