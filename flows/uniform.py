"""The flows of the stages that need no flow code of their own: every stage of the registry whose ``flow`` is
``flows.uniform:<stage>`` gets a module-level Prefect flow object here (:func:`flows.runner.uniform_flow`:
params -> plan -> one task per unit -> finish), deployable as ``flows/uniform.py:<stage>``.

``python -m flows.uniform STAGE [--params-path ...]`` runs one of them.
"""

from __future__ import annotations

import sys

from anavi.stages.registry import STAGES
from flows.runner import uniform_flow

#: stage name -> its flow
FLOWS = {s.name: uniform_flow(s.name) for s in STAGES.values() if s.flow == f"{__name__}:{s.name}"}
globals().update(FLOWS)

if __name__ == "__main__":
    from flows.api import script

    if len(sys.argv) < 2 or sys.argv[1] not in FLOWS:
        sys.exit(f"usage: python -m flows.uniform STAGE [options] (STAGE: {', '.join(FLOWS)})")
    stage = sys.argv.pop(1)
    sys.exit(script(f"flows.uniform:{stage}"))
