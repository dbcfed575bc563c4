"""The claim's words follow the statistics: "more accurate" exactly where the Holm-adjusted interval is below 1."""

from __future__ import annotations

import numpy as np

from anavi.evaluation.claims import vision_claims
from anavi.report.blocks import Bullets, Para
from anavi.report.claims_section import claim_summary, claims_section


def _metrics(look_sd: float) -> dict:
    """24 scenes x 20 pairs; `look` errs with sd ``look_sd`` dB, the reference `law` with 4 dB."""
    rng = np.random.default_rng(1)
    sc = np.repeat([f"s{i:02d}" for i in range(24)], 20)
    sids = [f"p{i}" for i in range(len(sc))]
    true = rng.normal(80, 8, size=len(sc))
    preds = {"law": true + rng.normal(0, 4, size=len(sc)), "look": true + rng.normal(0, look_sd, size=len(sc))}
    los = rng.random(len(sc)) < 0.5
    claims = vision_claims(sids, sc, true, preds, los, ["look"], ["law"], {"law": 4.0, "look": 3.0})
    models = {r: {"mae_db": float(np.abs(p - true).mean()), "network": r, "acc_3db": 0.5, "by_line_of_sight": {}}
              for r, p in preds.items()}
    return {"claims": claims, "models": models, "val_mae_db": {"law": 4.0, "look": 3.0}}


def _text(blocks) -> str:
    out = []
    for b in blocks:
        if isinstance(b, Para):
            out.append(b.text)
        elif isinstance(b, Bullets):
            out.extend(b.items)
    return "\n".join(out)


def test_a_clear_win_is_called_more_accurate():
    m = _metrics(2.0)
    c = m["claims"]["all_pairs"]["comparisons"]["look"]
    assert c["verdict"] == "better" and c["adjusted_ci"][1] < 1
    text = _text(claim_summary(m))
    assert "`look`: MAE" in text and "more accurate than `law`." in text
    assert "1 is more accurate than it" in text
    tables = [b for b in claims_section(m, {}) if getattr(b, "caption", None) == "claims"]
    assert tables and tables[0].rows[0][-1] == "more accurate than `law`"


def test_no_difference_is_never_called_a_win():
    m = _metrics(4.0)  # the same error as the reference
    c = m["claims"]["all_pairs"]["comparisons"]["look"]
    assert c["verdict"] == "no_clear_difference" and c["adjusted_ci"][0] < 1 < c["adjusted_ci"][1]
    text = _text(claim_summary(m))
    assert "more accurate than `law`" not in text and "no clear difference from `law`." in text
    assert "0 are more accurate than it" in text


def test_the_summary_names_the_vision_model_of_lowest_validation_mae_not_test():
    from anavi.report.claims_section import lead_summary

    models = {"dirdismlp": {"network": "dirdismlp", "mae_db": 6.0},
              "look_rgb": {"network": "look_rgb", "mae_db": 4.0},  # best on test, not on validation
              "look_depth": {"network": "look_depth", "mae_db": 4.5},
              "oracle_geometry": {"network": "oracle_geometry", "mae_db": 3.0}}
    val = {"dirdismlp": 5.9, "look_rgb": 5.0, "look_depth": 4.8, "oracle_geometry": 3.1}
    blocks = lead_summary({"models": models, "val_mae_db": val, "claims": {"reference": "dirdismlp"}})
    lead, refs = blocks[0].text, blocks[1].text
    assert lead.startswith("**Best model of what the robot sees: `look_depth`**, the lowest validation MAE (4.80 dB)")
    assert "test MAE 4.50 dB" in lead and "oracle" not in lead
    assert refs.startswith("**References, not models of what the robot sees**") and "`oracle_geometry` 3.00 dB" in refs
