"""The tiny project the report tests share (trained and evaluated once per session)."""

import pytest

from anavi import stages
from anavi.config import EvaluateParams
from tests.support.tables import make_project


@pytest.fixture(scope="session")
def project(tmp_path_factory):
    """``tests.support.tables.make_project`` with the evaluate stage run on its test split."""
    d = make_project(tmp_path_factory.mktemp("report"))
    cfg = EvaluateParams(bootstrap=100, primary=["pano", "ego"], reference_candidates=["dislinreg", "dirdismlp"])
    results = [stages.predict_run(r, ck, d["labels"], d["views"], "test")
               for r, ck in stages.plan_evaluate(cfg, None, d["train"])]
    d["metrics"] = stages.finish_evaluate(cfg, results, d["labels"], d["poses"], d["evaluate"])
    return d
