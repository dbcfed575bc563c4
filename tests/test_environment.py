"""The environment is the lock: ``make install`` installs ``requirements.lock`` and nothing else."""

from __future__ import annotations

import re

import pytest

from anavi.environment import LOCK_FILE, installed_versions, lock_digest, lock_mismatches, normalise, read_lock
from tests.code_deps import ROOT

LOCK = ROOT / LOCK_FILE


def test_the_running_versions_are_the_locked_ones():
    """Every locked package at its locked version, and nothing installed that the lock does not list."""
    mismatches = lock_mismatches(read_lock(LOCK), installed_versions())
    assert not mismatches, (f"this environment is not {LOCK_FILE} (run `make install`; after editing "
                            f"pyproject.toml, `make lock`): " + "; ".join(mismatches[:10]))


def test_every_pin_has_hashes_and_pyproject_pins_agree():
    """``pip install --require-hashes`` needs a hash on every pin; the exact pins of pyproject.toml are the
    lock's versions (a lock made before an edit of pyproject.toml fails here)."""
    text = LOCK.read_text()
    blocks = re.split(r"\n(?=[A-Za-z0-9])", text.split("\n", 2)[2])  # one block per pinned package
    for block in blocks:
        if "==" in block.splitlines()[0]:
            assert "--hash=sha256:" in block, f"{LOCK_FILE}: no hash for {block.splitlines()[0]}"
    lock = read_lock(LOCK)
    pins = re.findall(r'"([A-Za-z0-9._-]+)==([^"]+)"', (ROOT / "pyproject.toml").read_text())
    assert pins, "pyproject.toml pins torch, torchvision and rlr-audio-propagation"
    for name, version in pins:
        assert lock[normalise(name)] == version, name


def test_mismatches_name_the_package():
    lock = {"numpy": "2.4.6", "torch": "2.14.1"}
    assert lock_mismatches(lock, {"numpy": "2.4.6", "torch": "2.14.1", "pip": "23.2.1", "anavi": "0.1.0"}) == []
    assert lock_mismatches(lock, {"numpy": "2.3.0", "requests": "2.0"}) == [
        "numpy: locked 2.4.6, installed 2.3.0", "torch: locked 2.14.1, installed nothing",
        "requests: installed 2.0, not in the lock"]


def test_read_lock_rejects_what_is_not_a_lock(tmp_path):
    bad = tmp_path / "x.lock"
    bad.write_text("numpy==1\nnumpy==2\n")
    with pytest.raises(ValueError, match=r"x.lock:2: numpy is pinned twice"):
        read_lock(bad)
    bad.write_text("# nothing\n")
    with pytest.raises(ValueError, match="pins no package"):
        read_lock(bad)


def test_the_digest_names_the_lock(tmp_path):
    assert lock_digest(tmp_path) is None
    (tmp_path / LOCK_FILE).write_text("numpy==2.4.6\n")
    assert re.fullmatch(r"[0-9a-f]{16}", lock_digest(tmp_path))
    assert lock_digest(ROOT) != lock_digest(tmp_path)
