"""The per-model files of ``dvc metrics show`` (``data/evaluate/metrics/<model>.json``)."""

from anavi.evaluation.dvc_metrics import MODEL_METRIC_KEYS, model_metrics


def _model(mae, vs=None):
    return {"mae_db": mae, "rmse_db": mae * 1.5, "acc_1db": 0.1, "acc_3db": 0.3, "acc_5db": 0.5,
            "vs_baselines": vs or {}}


def test_one_row_per_model_with_the_same_few_keys_and_the_interval_to_the_reference():
    metrics = {
        "n_pairs": 10, "n_scenes": 5, "label_noise": {}, "claims": {"reference": "dirdismlp"},
        "models": {
            "heuristic": _model(12.0, {"dirdismlp": {"ratio": 2.0, "ratio_ci95": [1.5, 2.5]}}),
            "dirdismlp": _model(6.0, {"heuristic": {"ratio": 0.5, "ratio_ci95": [0.4, 0.6]}}),
            "look_rgb": _model(4.5, {"heuristic": {"ratio": 0.375, "ratio_ci95": [0.3, 0.4]},
                                     "dirdismlp": {"ratio": 0.75, "ratio_ci95": [0.69, 0.82]}}),
        },
    }
    rows = model_metrics(metrics)
    assert list(rows) == ["heuristic", "dirdismlp", "look_rgb"]
    assert all(list(r) == list(MODEL_METRIC_KEYS) for r in rows.values()) and len(MODEL_METRIC_KEYS) == 8
    assert rows["look_rgb"] == {"mae_db": 4.5, "rmse_db": 6.75, "acc_1db": 0.1, "acc_3db": 0.3, "acc_5db": 0.5,
                                "ratio_vs_reference": 0.75, "ratio_ci95_low": 0.69, "ratio_ci95_high": 0.82}
    assert rows["heuristic"]["ratio_ci95_low"] == 1.5 and rows["heuristic"]["ratio_vs_reference"] == 2.0
    assert rows["dirdismlp"]["ratio_vs_reference"] == 1.0  # the reference: no interval of its own
    assert rows["dirdismlp"]["ratio_ci95_low"] is None and rows["dirdismlp"]["ratio_ci95_high"] is None


def test_without_a_reference_the_ratio_columns_are_empty():
    metrics = {"n_pairs": 4, "n_scenes": 2, "label_noise": {}, "models": {"pano": _model(5.0)}}
    row = model_metrics(metrics)["pano"]
    assert row["mae_db"] == 5.0
    assert row["ratio_vs_reference"] is None and row["ratio_ci95_low"] is None and row["ratio_ci95_high"] is None
