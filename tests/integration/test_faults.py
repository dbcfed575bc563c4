"""Bad input and faults, on the outputs of the smoke run (``smoke`` fixture): a truncated shard in the input of
each stage, a missing input folder, a read-only ``data/`` and a full disk during the writes.

Each gives a one-line error naming the file or folder and a non-zero exit, leaves the stage's output folder as
it was (no half-written folder, no staging folder), and once the fault is fixed the next run writes the same
bytes as the clean run.  A read-only ``data/`` and a full disk are real: a read-only bind mount (or, for a
user without root, folders without write permission) and a small tmpfs (root and mount(2); without them the
full-disk test is skipped, saying so).
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from tests.support.projects import run_cli

#: Every stage with (the input file to truncate, relative to data/, as a glob; the command; data folders used).
STAGES = {
    "poses": ("scenes/scenes.parquet", ["poses"], ["scenes"]),
    "rir": ("poses/samples/*/*/part-0.parquet", ["rir"], ["scenes", "poses"]),
    "labels": ("rir/samples/*/*/part-0.parquet", ["labels"], ["rir", "poses"]),
    "views": ("poses/samples/*/*/part-0.parquet", ["views"], ["scenes", "poses"]),
    "train": ("views/samples/*/*/part-0.parquet", ["train", "pano", "--no-progress"], ["labels", "views"]),
    # the tiny params compare the recordings with look_rgb (tests/data/params-tiny.yaml recordings.compare)
    "recordings": ("train/look_rgb/best.pt", ["recordings"], ["recordings_demo", "train/look_rgb"]),
    "maps": ("scenes/scenes.parquet", ["maps"], ["scenes", "poses"]),
    "evaluate": ("labels/samples/*/*/part-0.parquet", ["evaluate"], ["labels", "views", "poses", "train", "maps",
                                                                  "scenes"]),
    "plan": ("maps/cells/*/*/part-0.parquet", ["plan"], ["poses", "maps", "train/pano", "recordings"]),
    "report": ("recordings/recordings.parquet", ["report"], ["evaluate", "train", "recordings", "plan"]),
}


def out_of(stage: str) -> str:
    return "train/pano" if stage == "train" else stage


def tree(folder: Path) -> dict[str, str]:
    """sha256 of every file under ``folder`` (empty when it does not exist), but the stage folders' locks
    (``data/.<stage>.lock``: empty files that stay, not output; ``anavi.io.staged_dir``)."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file() and not LOCK.fullmatch(p.name)} if folder.exists() else {}


LOCK = re.compile(r"\.[^/]+\.lock")


def workdir(smoke: dict, root: Path, stage: str, copy: tuple[str, ...] = ()) -> Path:
    """A project for ``stage``: the smoke run's params, its output folder and ``copy`` copied, the other inputs
    linked (read only by the stage)."""
    src = smoke["a"] / "data"
    (root / "data").mkdir(parents=True, exist_ok=True)
    shutil.copy(smoke["a"] / "params.yaml", root / "params.yaml")
    shutil.copy(smoke["a"] / "requirements.lock", root / "requirements.lock")  # the report names its digest
    for rel in sorted({*STAGES[stage][2], out_of(stage), *copy}):
        dest = root / "data" / rel
        if dest.exists() or not (src / rel).exists():
            continue
        dest.parent.mkdir(parents=True, exist_ok=True)
        if rel == out_of(stage) or rel in copy or any(c.startswith(rel + "/") for c in copy):
            shutil.copytree(src / rel, dest)
        else:
            dest.symlink_to(src / rel, target_is_directory=True)
    return root


def staging_left(data: Path) -> list[str]:
    return [str(p) for p in data.rglob(".*.tmp")]


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


@pytest.mark.parametrize("stage", sorted(STAGES))
def test_truncated_input_is_one_line_naming_the_file(smoke, tmp_path, capsys, stage):
    pattern, args, _ = STAGES[stage]
    victim_rel = str(min((smoke["a"] / "data").glob(pattern)).relative_to(smoke["a"] / "data"))
    wd = workdir(smoke, tmp_path, stage, copy=(str(Path(victim_rel).parent),))
    victim = wd / "data" / victim_rel
    victim.write_bytes(victim.read_bytes()[: victim.stat().st_size // 2])
    before = tree(wd / "data" / out_of(stage))
    assert run_cli(wd, *args) == 2
    err = one_line_error(capsys)
    assert err.startswith(f"anavi {args[0]}: error: ") and victim_rel in err, err
    assert tree(wd / "data" / out_of(stage)) == before  # the last output is kept as it was
    assert not staging_left(wd / "data")


@pytest.mark.parametrize(("stage", "missing"), [
    ("poses", "scenes"), ("rir", "poses"), ("labels", "rir"), ("views", "poses"), ("train", "labels"),
    ("recordings", "recordings_demo"), ("maps", "poses"), ("evaluate", "views"), ("plan", "maps"),
    ("report", "evaluate")])
def test_missing_input_folder_is_one_line_naming_it(smoke, tmp_path, capsys, stage, missing):
    wd = workdir(smoke, tmp_path, stage)
    gone = wd / "data" / missing
    gone.unlink() if gone.is_symlink() else shutil.rmtree(gone)
    before = tree(wd / "data" / out_of(stage))
    rc = run_cli(wd, *STAGES[stage][1])
    err = one_line_error(capsys)
    assert rc == 2 and f"data/{missing}" in err, err
    assert tree(wd / "data" / out_of(stage)) == before
    assert not staging_left(wd / "data")


def test_the_run_after_a_fixed_input_writes_the_clean_bytes(smoke, tmp_path, capsys):
    wd = workdir(smoke, tmp_path, "labels", copy=("rir",))  # (poses linked)
    victim = min((wd / "data/rir/samples").rglob("part-0.parquet"))
    good = victim.read_bytes()
    victim.write_bytes(good[:100])
    assert run_cli(wd, "labels") == 2
    victim.write_bytes(good)  # fixed
    assert run_cli(wd, "labels") == 0
    assert tree(wd / "data/labels") == tree(smoke["a"] / "data/labels")


# ------------------------------------------------------------------------------------- real file systems
def _can_mount(tmp_path: Path) -> bool:
    probe = tmp_path / "probe"
    probe.mkdir()
    if os.geteuid() != 0:
        return False
    ok = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(probe)], capture_output=True,
                        check=False).returncode == 0
    if ok:
        subprocess.run(["umount", str(probe)], check=True)
    return ok


@contextmanager
def mounted(*args: str, target: Path, read_only: bool = False) -> Iterator[None]:
    """``mount ARGS TARGET`` (then remounted read-only when asked) for the body; unmounted after it."""
    subprocess.run(["mount", *args, str(target)], check=True, capture_output=True)
    try:
        if read_only:
            subprocess.run(["mount", "-o", "remount,bind,ro", str(target)], check=True, capture_output=True)
        yield
    finally:
        subprocess.run(["umount", str(target)], check=True, capture_output=True)


@contextmanager
def read_only(data: Path, tmp_path: Path) -> Iterator[str]:
    """``data`` read-only for the body: a read-only bind mount (root), else no write permission on its folders
    (a user without root); yields the reason a write then fails with."""
    if _can_mount(tmp_path):
        with mounted("--bind", str(data), target=data, read_only=True):
            yield "Read-only file system"
        return
    if os.geteuid() == 0:
        pytest.skip("root without mount(2): no way to make data/ read-only here (root ignores permissions)")
    folders = [data, *(p for p in data.rglob("*") if p.is_dir() and not p.is_symlink())]
    for f in folders:
        f.chmod(0o555)
    try:
        yield "Permission denied"
    finally:
        for f in folders:
            f.chmod(0o755)


def test_read_only_data_is_one_line_and_changes_nothing(smoke, tmp_path, capsys):
    wd = workdir(smoke, tmp_path / "project", "views", copy=("scenes", "poses"))
    data = wd / "data"
    before = tree(data)
    with read_only(data, tmp_path) as reason:
        rc = run_cli(wd, "views")
        err = one_line_error(capsys)
        # the first write is the folder's lock (data/.views.lock), beside the folder
        assert rc == 1 and err.startswith("anavi views: error: ") and ("data/views" in err or "data/.views.lock" in err), err
        assert reason in err
    assert tree(data) == before and not staging_left(data)
    assert run_cli(wd, "views") == 0  # writable again: the clean bytes
    assert tree(data / "views") == tree(smoke["a"] / "data/views")


def test_full_disk_during_the_writes_leaves_nothing_half_written(smoke, tmp_path, capsys):
    if not _can_mount(tmp_path):
        pytest.skip("a full disk needs root and mount(2) (a small tmpfs); not possible here")
    src = smoke["a"] / "data"
    wd = tmp_path / "project"
    (wd / "data").mkdir(parents=True)
    shutil.copy(smoke["a"] / "params.yaml", wd / "params.yaml")
    shutil.copy(smoke["a"] / "requirements.lock", wd / "requirements.lock")  # the report names its digest
    inputs = ("evaluate", "recordings", "plan")
    need = sum(len(p.read_bytes()) for d in inputs for p in (src / d).rglob("*") if p.is_file())
    need += (src / "pretrain/predictions.png").stat().st_size
    size_kb = (need + 4096 * 200) // 1024 + 256  # room for the inputs and a few hundred KB, not the report
    data = wd / "data"
    with mounted("-t", "tmpfs", "-o", f"size={size_kb}k", "tmpfs", target=data):
        for d in inputs:
            shutil.copytree(src / d, data / d)
        (data / "train").mkdir()
        for run_dir in (src / "train").iterdir():  # the report reads the training summaries and curves only
            if run_dir.is_dir():
                (data / "train" / run_dir.name).mkdir()
                for name in ("summary.json", "metrics.csv"):
                    shutil.copy(run_dir / name, data / "train" / run_dir.name / name)
        for d, names in (("labels", ("summary.json",)), ("pretrain", ("summary.json", "predictions.png"))):
            (data / d).mkdir()  # and the label checks' and the pretrained encoder's summaries
            for name in names:
                shutil.copy(src / d / name, data / d / name)
        before = tree(data)
        rc = run_cli(wd, "report")
        err = one_line_error(capsys)
        assert rc == 1 and err.startswith("anavi report: error: ") and "data/report/" in err, err
        assert "No space left on device" in err
        assert tree(data) == before and not staging_left(data)  # nothing of the report left behind
        subprocess.run(["mount", "-o", f"remount,size={size_kb + 8192}k", str(data)], check=True)  # disk freed
        assert run_cli(wd, "report") == 0
        assert tree(data / "report") == tree(src / "report")
