"""The flows of the stages that need no flow code of their own: every stage of the registry whose ``flow`` is
``flows.uniform:<stage>`` gets a module-level Prefect flow object here (:func:`flows.runner.uniform_flow`:
params -> plan -> one task per unit -> finish), deployable as ``flows/uniform.py:<stage>``.

``python -m flows.uniform STAGE [--params-path ...]`` runs one of them.
"""

from __future__ import annotations

import sys

from anavi.stages.registry import STAGES
from flows.runner import uniform_flow

#: This module's name (also when it runs as ``__main__``): a registry entry's ``flow`` names it.
MODULE = "flows.uniform"
#: stage name -> its flow
FLOWS = {s.name: uniform_flow(s.name) for s in STAGES.values() if s.flow == f"{MODULE}:{s.name}"}
globals().update(FLOWS)

if __name__ == "__main__":
    from flows.api import script

    if len(sys.argv) < 2 or sys.argv[1] not in FLOWS:
        sys.exit(f"usage: python -m flows.uniform STAGE [options] (STAGE: {', '.join(FLOWS)})")
    stage = sys.argv.pop(1)
    sys.exit(script(f"{MODULE}:{stage}"))  # the module's own flow object, not __main__'s
