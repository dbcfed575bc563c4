"""Flow of the ``pretrain`` stage: one training job, as ``train`` (no fan-out to orchestrate, so no Prefect).

The output folder is built in a staging sibling and swapped in only when training finished, so an
interrupted or failed run leaves ``data/pretrain`` as it was.
"""

from __future__ import annotations

from pathlib import Path

from anavi.config import PretrainParams
from anavi.io import staged_dir
from anavi.stages.pretrain import pretrain_run


def run_pretrain(cfg: PretrainParams, views_dir: str | Path, out_dir: str | Path, progress: bool = True) -> dict:
    """Pretrain the image encoder on ``views_dir``'s renders into ``out_dir``; returns its summary."""
    with staged_dir(Path(out_dir).resolve()) as tmp:
        return pretrain_run(cfg, Path(views_dir).resolve(), tmp, progress=progress)
