"""Helpers shared by the test modules (no fixtures: those live in the ``conftest.py`` files, which import
from here).  A test module imports helpers from this package, never from another test module or a conftest.

- :mod:`tests.support.params`: the tiny params (one overlay, ``tests/data/params-tiny.yaml``, and its named
  variants) and the one merge helper, :func:`~tests.support.params.tiny_params`
- :mod:`tests.support.projects`: ``anavi`` in-process (:func:`~tests.support.projects.run_cli`), the
  environment of ``dvc`` / ``anavi`` / ``prefect`` subprocesses (:func:`~tests.support.projects.tool_env`), copies of the
  repository (git repositories, DVC projects)
- :mod:`tests.support.acoustics`: closed-form room acoustics (Sabine, Eyring, Schroeder T20), an OBJ shoebox
- :mod:`tests.support.planning`: synthetic navigability grids and the robot's speed actions
- :mod:`tests.support.tables`: synthetic labels / views tables, trained runs, acoustic maps, markdown tables
- :mod:`tests.support.docs`: the Data table of docs/ARCHITECTURE.md

(``tests/engine_noise.py``, ``tests/code_deps.py`` and ``tests/recordings/synth.py`` are helper modules too.)
"""
