"""The docs' one-off measurements, each a script with a ``main``: ``python scripts/<name>.py``,
``python -m scripts.<name>`` or its console script ``impedance-<name>`` (underscores as hyphens,
pyproject's ``[project.scripts]``)."""
