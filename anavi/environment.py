"""The locked environment: ``requirements.lock`` (``make lock``) and what the running interpreter has.

``make install`` installs every package at the version and hashes of ``requirements.lock`` and nothing
else; the report's provenance and every run record name the lock by :func:`lock_digest`, and
``tests/test_environment.py`` checks :func:`lock_mismatches` against the running interpreter.
"""

from __future__ import annotations

import hashlib
import re
from importlib import metadata
from pathlib import Path

#: The lock file, at the project's root (where ``dvc repro`` and the ``anavi`` stages run).
LOCK_FILE = "requirements.lock"

#: Installed distributions the lock does not list: the installer, and anavi itself (``pip install -e .``).
NOT_LOCKED = frozenset({"pip", "anavi"})

_PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s;\\]+)")


def normalise(name: str) -> str:
    """A distribution name in PEP 503 form (``ruamel.yaml`` -> ``ruamel-yaml``)."""
    return re.sub(r"[-_.]+", "-", name).lower()


def lock_digest(root: str | Path = ".") -> str | None:
    """SHA-256 (16 hex chars) of ``root/requirements.lock``; ``None`` where there is no lock file."""
    path = Path(root) / LOCK_FILE
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    except FileNotFoundError:
        return None


def read_lock(path: str | Path) -> dict[str, str]:
    """``{normalised name: version}`` of every ``name==version`` line of a lock file.

    Raises
    ------
    ValueError
        When the file pins one package twice or pins nothing (names the file and the line).
    """
    pins: dict[str, str] = {}
    for k, line in enumerate(Path(path).read_text().splitlines(), 1):
        m = _PIN.match(line)
        if m:
            name = normalise(m.group(1))
            if name in pins:
                raise ValueError(f"{path}:{k}: {name} is pinned twice")
            pins[name] = m.group(2)
    if not pins:
        raise ValueError(f"{path}: pins no package (not a lock file?)")
    return pins


def installed_versions() -> dict[str, str]:
    """``{normalised name: version}`` of every distribution the running interpreter can import."""
    return {normalise(d.metadata["Name"]): d.version for d in metadata.distributions() if d.metadata["Name"]}


def lock_mismatches(lock: dict[str, str], installed: dict[str, str]) -> list[str]:
    """One line per difference between a lock and an environment: a locked package missing or at another
    version, or an installed one the lock does not list (except :data:`NOT_LOCKED`)."""
    out = [f"{n}: locked {v}, installed {installed.get(n, 'nothing')}" for n, v in sorted(lock.items())
           if installed.get(n) != v]
    out += [f"{n}: installed {v}, not in the lock" for n, v in sorted(installed.items())
            if n not in lock and n not in NOT_LOCKED]
    return out
