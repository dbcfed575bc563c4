"""The report's "What the listener hears" section from an evaluation.json ``listener`` entry."""

from anavi.report.blocks import Bullets, Heading, Para, Table
from anavi.report.inputs import ReportInputs
from anavi.report.listener_section import listener_section


def _model(mae, lo, hi, bias=0.1):
    return {"mae_laeq_db": mae, "mae_laeq_ci95": [lo, hi], "bias_laeq_db": bias, "mae_lafmax_db": mae + 0.2,
            "n_pairs": 40, "n_scenes": 8}


def _entry():
    comp = {"model": "look_rgbd", "reference": "distance_law", "ratio": 0.8, "ci95": [0.7, 0.9],
            "adjusted_ci": [0.68, 0.92], "scenes_better": 7, "n_scenes": 8, "verdict": "better"}
    action = {"models": {"look_rgbd": _model(1.2, 1.0, 1.4), "distance_law": _model(1.5, 1.3, 1.8),
                         "heuristic": _model(9.0, 8.0, 10.0, -9.0), "octave_shortcut": _model(0.3, 0.2, 0.4)},
              "shortcut": {"mae_db": 0.3, "p95_db": 0.6, "max_db": 0.9, "target_db": 0.5, "met": True},
              "comparisons": {"look_rgbd": comp}, "reference": "distance_law"}
    tonal = {**action, "shortcut": {"mae_db": 0.9, "p95_db": 2.0, "max_db": 2.5, "target_db": 0.5, "met": False}}
    return {"actions": {"vacuum/clean/normal": action, "stretch/move_forward/fast": tonal}, "n_pairs": 40,
            "reference": "distance_law", "reference_reason": "lowest validation gain MAE", "primary": ["look_rgbd"],
            "best": "look_rgbd", "map_id": "home_0001-fixed_listener-0",
            "gains_mae_db": {"look_rgbd": {"gain_db_63": 2.0, "gain_db_125": 1.5, "mean": 1.75}},
            "gain_keys": ["gain_db_63", "gain_db_125"],
            "sources": {"vacuum/clean/normal": {"laeq_1m_db": 61.1, "lafmax_1m_db": 62.0, "duration_s": 2.3}}}


def test_the_section_gives_each_action_its_table_claim_and_the_shortcut_error():
    blocks = listener_section(ReportInputs(metrics={"listener": _entry()},
                                           recordings=[{"synthetic": True, "status": "ok"}]))
    text = " ".join(b.text for b in blocks if isinstance(b, (Heading, Para)))
    assert "What the listener hears" in text and "synthetic demo session" in text
    assert "steady-state, band-averaged estimate" in text
    bullets = [i for b in blocks if isinstance(b, Bullets) for i in b.items]
    assert any("within the 0.50 dB target" in i for i in bullets) and any("**above** the 0.50 dB" in i for i in bullets)
    assert any("MAE ratio 0.800 [0.700, 0.900], Holm [0.680, 0.920] against `distance_law`, better in 7 of 8 "
               "scenes: more accurate than `distance_law`" in i for i in bullets)
    tables = [b for b in blocks if isinstance(b, Table)]
    first = tables[0]
    assert first.headers[:3] == ("model", "LAeq MAE (dB)", "95 % interval (scenes)")
    assert [r[0] for r in first.rows] == ["look_rgbd", "distance_law", "heuristic",
                                          "octave shortcut (the simulated gains)"]
    assert first.rows[0][1:3] == ("1.20", "1.00–1.40")
    assert tables[-1].headers == ("model", "63 Hz", "125 Hz", "mean")


def test_without_a_listener_entry_it_says_why():
    blocks = listener_section(ReportInputs(metrics={}))
    assert isinstance(blocks[1], Para) and "not evaluated" in blocks[1].text
