"""evaluate.py on heightmap images, the CLI shorthand, and Table 5 against scikit-learn."""

import json

import cv2
import numpy as np
import pytest
import torch

from helpers import compose_config
from trav_nets.eval.compare import compare_on_statistics, table_markdown
from trav_nets.export import export_predictor, predictor_meta
from trav_nets.run import evaluate
from trav_nets.tasks import HeightmapTraversabilityTask


def _predictor_file(tmp_path, s=24, res=0.04):
    task = HeightmapTraversabilityTask(patch_size=s, resolution_m=res).eval()
    meta = predictor_meta(task.build_predictor())
    report = export_predictor(task.build_predictor(json.dumps(meta)), tmp_path / "pred")
    return report["paths"]


@pytest.mark.parametrize("fmt", ["ts", "pt2"])
def test_evaluate_heightmap_image(tmp_path, fmt):
    rng = np.random.default_rng(0)
    img = np.cumsum(np.cumsum(rng.normal(size=(90, 90)), 0), 1)
    img = np.round((img - img.min()) / np.ptp(img) * 255).astype(np.uint8)
    png = tmp_path / "terrain.png"
    cv2.imwrite(str(png), img)
    paths = _predictor_file(tmp_path)
    cfg = compose_config(
        "evaluate",
        [
            f"predictor_path={paths[fmt]}",
            f"heightmap.path={png}",
            "heightmap.size_m=3.6",
            "heightmap.height_range_m=1.0",
            "headings=4",
        ],
        tmp_path / "eval",
    )
    res = evaluate(cfg)
    info = res["heightmaps"]["terrain.png"]
    assert info["resolution_m"] == pytest.approx(0.04)
    assert 0.0 <= info["traversable_fraction_min"] <= 1.0
    out = tmp_path / "eval" / "run"
    assert (out / "maps" / "terrain_overview.png").is_file()
    z = np.load(out / "maps" / "terrain_maps.npz")
    assert z["probability"].shape[0] == 4
    assert json.loads((out / "metrics.json").read_text())["heightmaps"]


def test_heightmap_shorthand():
    from trav_nets.cli.jobs import ARGV_HOOKS

    argv = ["evaluate.py", "heightmap=a.png", "heightmap.size_m=10", "predictor_path=p.ts"]
    assert ARGV_HOOKS["evaluate"](argv) == [
        "evaluate.py",
        "heightmap.path=a.png",
        "heightmap.size_m=10",
        "predictor_path=p.ts",
    ]


def test_table5_methods_against_direct_sklearn():
    pytest.importorskip("sklearn")
    from sklearn.metrics import roc_auc_score
    from sklearn.neighbors import KNeighborsClassifier
    from sklearn.preprocessing import StandardScaler

    rng = np.random.default_rng(0)
    X = rng.normal(size=(600, 6))
    y = (X[:, 0] + 0.5 * X[:, 3] + 0.3 * rng.normal(size=600) > 0).astype(int)
    rows = compare_on_statistics(X[:400], y[:400], X[400:], y[400:], max_train=5000)
    assert {"SVC(C=0.01)", "SVC(C=1)", "SVC(C=100)", "GaussianNB()", "LinearSVC(C=1.0)"} <= set(
        rows
    )
    sc = StandardScaler().fit(X[:400])
    knn = KNeighborsClassifier(3).fit(sc.transform(X[:400]), y[:400])
    ref_auc = roc_auc_score(y[400:], knn.predict_proba(sc.transform(X[400:]))[:, 1])
    assert rows["KNeighborsClassifier(n_neighbors=3)"]["auc"] == pytest.approx(ref_auc, abs=1e-6)
    assert rows["DummyClassifier(most_frequent)"]["auc"] == pytest.approx(0.5)
    assert rows["LogisticRegression [trav_nets.baselines]"]["auc"] > 0.9
    assert "| SVC(C=1) |" in table_markdown(rows, "t")


def test_table5_thesis_scaling_feeds_raw_statistics():
    """scaling="none" (the thesis's script): kNN on the raw statistics, no scaler."""
    pytest.importorskip("sklearn")
    from sklearn.metrics import roc_auc_score
    from sklearn.neighbors import KNeighborsClassifier

    rng = np.random.default_rng(3)
    X = rng.normal(size=(600, 6)) * np.array([1, 100, 1, 0.01, 1, 1])  # scales differ
    y = (X[:, 0] - 0.02 * X[:, 1] + 0.3 * rng.normal(size=600) > 0).astype(int)
    raw = compare_on_statistics(X[:400], y[:400], X[400:], y[400:], scaling="none")
    ref = KNeighborsClassifier(3).fit(X[:400], y[:400]).predict_proba(X[400:])[:, 1]
    ref_auc = roc_auc_score(y[400:], ref)
    assert raw["KNeighborsClassifier(n_neighbors=3)"]["auc"] == pytest.approx(ref_auc, abs=1e-6)
    scaled = compare_on_statistics(X[:400], y[:400], X[400:], y[400:], scaling="standard")
    assert scaled["KNeighborsClassifier(n_neighbors=3)"]["auc"] != pytest.approx(ref_auc, abs=1e-3)
    with pytest.raises(ValueError, match="compare_scaling='minmax'"):
        compare_on_statistics(X[:400], y[:400], X[400:], y[400:], scaling="minmax")


def test_stratified_folds_deal_each_class_evenly():
    from trav_nets.eval.compare import stratified_folds

    y = np.array([0] * 13 + [1] * 7)
    fold = stratified_folds(y, 3, seed=1)
    for c, n in ((0, 13), (1, 7)):
        counts = np.bincount(fold[y == c], minlength=3)
        assert counts.sum() == n and counts.max() - counts.min() <= 1
    assert not np.array_equal(fold, stratified_folds(y, 3, seed=2))
    with pytest.raises(ValueError, match="class 1 has only 7 samples"):
        stratified_folds(y, 8, seed=0)
    with pytest.raises(ValueError, match="at least 2 folds"):
        stratified_folds(y, 1, seed=0)


def test_cross_validation_rows_average_sklearn_on_the_same_folds():
    pytest.importorskip("sklearn")
    from sklearn.metrics import roc_auc_score
    from sklearn.naive_bayes import GaussianNB

    from trav_nets.eval.compare import cross_validate_statistics, stratified_folds

    rng = np.random.default_rng(4)
    X = rng.normal(size=(300, 6))
    y = (X[:, 2] + 0.8 * rng.normal(size=300) > 0.3).astype(int)
    rows = cross_validate_statistics(X, y, folds=4, seed=7, scaling="none")
    fold = stratified_folds(y, 4, seed=7)
    aucs = []
    for k in range(4):
        m = GaussianNB().fit(X[fold != k], y[fold != k])
        aucs.append(roc_auc_score(y[fold == k], m.predict_proba(X[fold == k])[:, 1]))
    assert rows["GaussianNB()"]["auc"] == pytest.approx(np.mean(aucs), abs=1e-6)
    assert rows["GaussianNB()"]["auc_std"] == pytest.approx(np.std(aucs), abs=1e-6)
    assert "± " in table_markdown(rows, "cv")


def test_binary_metrics_against_sklearn():
    pytest.importorskip("sklearn")
    from sklearn.metrics import accuracy_score, balanced_accuracy_score, f1_score, roc_auc_score

    from trav_nets.eval import binary_metrics

    rng = np.random.default_rng(1)
    y = (rng.random(500) < 0.75).astype(int)
    p = np.clip(0.3 * y + rng.random(500) * 0.7, 0, 1)
    m = binary_metrics(p, y)
    assert m["auc"] == pytest.approx(roc_auc_score(y, p), abs=1e-6)
    assert m["acc"] == pytest.approx(accuracy_score(y, p >= 0.5), abs=1e-6)
    assert m["bacc"] == pytest.approx(balanced_accuracy_score(y, p >= 0.5), abs=1e-6)
    assert m["f1"] == pytest.approx(f1_score(y, p >= 0.5), abs=1e-6)


def test_one_decision_rule_p_at_least_half_in_every_metric():
    """Probabilities exactly at 0.5 count as traversable in acc, bacc and F1 alike."""
    from trav_nets.eval import binary_metric_collection, binary_metrics

    p = np.array([0.5, 0.5, 0.5, 0.2, 0.9, 0.49])
    y = np.array([1, 0, 0, 0, 1, 1])
    # by hand, decisions p >= 0.5: [1, 1, 1, 0, 1, 0]
    # acc 3/6; TPR 2/3, TNR 1/3 -> bacc 1/2; precision 2/4, recall 2/3 -> F1 4/7
    expected = {"acc": 3 / 6, "bacc": 0.5, "f1": 4 / 7}
    functional = binary_metrics(p, y)
    collection = binary_metric_collection()
    collection.update(torch.as_tensor(p, dtype=torch.float32), torch.as_tensor(y))
    logged = {k: float(v) for k, v in collection.compute().items()}
    for key, value in expected.items():
        assert functional[key] == pytest.approx(value, abs=1e-6), key
        assert logged[key] == pytest.approx(value, abs=1e-6), key


def test_auc_of_a_single_class_is_undefined_not_zero():
    from trav_nets.eval import binary_metric_collection, binary_metrics

    p, y = torch.tensor([0.9, 0.2, 0.7]), torch.tensor([1, 1, 1])
    assert np.isnan(binary_metrics(p, y)["auc"])
    collection = binary_metric_collection()
    collection.update(p, y)
    assert torch.isnan(collection.compute()["auc"])
    collection.reset()
    collection.update(p, torch.tensor([1, 0, 1]))
    assert float(collection.compute()["auc"]) == pytest.approx(1.0)


def test_perturbed_heights_are_quantised_to_the_step_with_a_random_datum():
    from trav_nets.eval.heightmap import perturb_heights

    rng = np.random.default_rng(0)
    x = torch.as_tensor(rng.normal(0, 0.1, (50, 1, 6, 6)), dtype=torch.float32)
    q = perturb_heights(x, quantise_m=0.012, seed=3)
    # each patch lies on its own grid of step 0.012 (shifted by a datum in [0, 0.012))
    steps = (q - q[:, :, :1, :1]) / 0.012
    assert torch.allclose(steps, steps.round(), atol=1e-3)
    assert (q - x).abs().max() <= 0.006 + 1e-6  # rounding moves a height by half a step at most
    noisy = perturb_heights(x, noise_m=0.01, seed=3)
    assert float((noisy - x).std()) == pytest.approx(0.01, rel=0.05)
    assert torch.equal(
        perturb_heights(x, 0.012, 0.01, seed=3), perturb_heights(x, 0.012, 0.01, seed=3)
    )
