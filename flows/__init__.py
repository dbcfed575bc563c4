"""Prefect flows: fan-out, retries and caching around the stage units of :mod:`anavi.stages`.

Orchestration only, no science.  Each flow builds its stage's output in a staging folder
(:func:`anavi.io.staged_dir`) and swaps it in only when every unit succeeded.
"""
