"""The proprio family's model parts: the net's spectrogram and normalisation, the Fourier
features of the AdaBoost predictor, the class metrics, the exported predictor's contract and
its bad-input messages, the layout checks (scipy, numpy and scikit-learn as references)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.signal
import torch

from trav_nets import baselines
from trav_nets.eval.metrics import confusion_metrics, confusion_percent, multiclass_metrics
from trav_nets.export import export_predictor, load_predictor, predictor_meta, read_meta
from trav_nets.export.proprio import FourierFeatures, example_windows
from trav_nets.features import fourier_features
from trav_nets.nets import HammingSpectrogram, ProprioSpectrogramCNN
from trav_nets.tasks import ProprioBaselineTask, ProprioClassificationTask

CLASSES = ["asphalt", "grass", "gravel"]
CHANNELS = ["imu.ax", "imu.ay", "imu.az", "imu.wx", "imu.wy", "imu.wz", "motors.cur_l"]
UNITS = ["m/s^2"] * 3 + ["rad/s"] * 3 + ["A"]
T = 170
LAYOUT = {"classes": CLASSES, "channels": CHANNELS, "units": UNITS, "rate_hz": 100.0,
          "window_samples": T}  # fmt: skip


def labelled_windows(n: int = 90, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    """(n, 7, T) windows whose vertical vibration frequency tells the class."""
    g = torch.Generator().manual_seed(seed)
    x = example_windows(CHANNELS, UNITS, T, n, seed)
    y = torch.arange(n) % 3
    t = torch.arange(T) / 100.0
    freq = torch.tensor([4.0, 12.0, 25.0])[y]
    x[:, 2] += 2.0 * torch.sin(2 * np.pi * freq[:, None] * t + torch.rand(n, 1, generator=g))
    return x, y


# ------------------------------------------------------------------ spectrogram, features
@pytest.mark.parametrize(("n_fft", "hop"), [(32, 8), (40, 20), (16, 3)])
def test_hamming_spectrogram_matches_scipy_stft(n_fft, hop):
    x = torch.randn(3, 2, T, dtype=torch.float64).float()
    got = HammingSpectrogram(n_fft, hop)(x).double().numpy()
    _, _, z = scipy.signal.stft(
        x.double().numpy(), window="hamming", nperseg=n_fft, noverlap=n_fft - hop,
        boundary=None, padded=False, detrend=False,
    )  # fmt: skip
    assert got.shape == z.shape
    np.testing.assert_allclose(got, np.abs(z), atol=2e-6)


def test_fit_normalisation_standardises_the_log_spectrogram_per_channel():
    x, _ = labelled_windows(40)
    net = ProprioSpectrogramCNN(len(CHANNELS), 3, T)
    net.fit_normalisation(x, batch_size=7)  # several passes
    _, _, z = scipy.signal.stft(x.double().numpy(), window="hamming", nperseg=32, noverlap=24,
                                boundary=None, padded=False, detrend=False)  # fmt: skip
    logs = np.log(np.abs(z) + 1e-6)  # (N, C, F, M)
    mean = logs.transpose(1, 0, 2, 3).reshape(len(CHANNELS), -1).mean(1)
    std = logs.transpose(1, 0, 2, 3).reshape(len(CHANNELS), -1).std(1)
    np.testing.assert_allclose(net.norm_mean.numpy(), mean, rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(net.norm_std.numpy(), std, rtol=1e-4)


@pytest.mark.parametrize("t", [170, 100, 300])
def test_fourier_features_module_matches_numpy_rfft(t):
    x = torch.randn(5, 4, t).float()
    got = FourierFeatures([2, 0, 1], t)(x).numpy()
    n_fft = max(t, 176)
    spec = np.abs(np.fft.rfft(x.double().numpy()[:, [2, 0, 1]], n=n_fft, axis=-1))[..., :89]
    w = np.full(89, 2.0)
    w[0] = 1.0
    if n_fft == 176:
        w[88] = 1.0  # the Nyquist bin of a 176-point transform
    ref = (spec * w / t).reshape(5, -1)
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(got, fourier_features(x[:, [2, 0, 1]]).double().numpy(), atol=1e-5)


# ------------------------------------------------------------------ class metrics
def test_class_metrics_match_scikit_learn():
    sk = pytest.importorskip("sklearn.metrics")
    rng = np.random.default_rng(0)
    y = rng.integers(0, 4, 300)
    logits = rng.normal(size=(300, 4)) + 1.5 * np.eye(4)[y]
    p = torch.softmax(torch.as_tensor(logits), 1).float()
    names = ["a", "b", "c", "d"]
    got = multiclass_metrics(p, torch.as_tensor(y), names, "test/")
    pred = p.argmax(1).numpy()
    prec, rec, f1, sup = sk.precision_recall_fscore_support(
        y, pred, labels=range(4), zero_division=0
    )
    assert got["test/acc"] == pytest.approx(sk.accuracy_score(y, pred))
    assert got["test/bacc"] == pytest.approx(sk.balanced_accuracy_score(y, pred))
    assert got["test/f1"] == pytest.approx(sk.f1_score(y, pred, average="macro"))
    assert got["test/auc"] == pytest.approx(
        sk.roc_auc_score(y, p.numpy(), multi_class="ovr"), abs=1e-6
    )
    for i, n in enumerate(names):
        assert got[f"test/precision/{n}"] == pytest.approx(prec[i])
        assert got[f"test/recall/{n}"] == pytest.approx(rec[i])
        assert got[f"test/f1/{n}"] == pytest.approx(f1[i])
        assert got[f"test/support/{n}"] == sup[i]


def test_confusion_in_sarvadevabhatla_form_by_hand():
    cm = torch.tensor([[8, 2, 0], [0, 0, 0], [1, 3, 6]])
    pct = confusion_percent(cm)
    assert pct[0].tolist() == [80.0, 20.0, 0.0] and pct[2].tolist() == [10.0, 30.0, 60.0]
    assert torch.isnan(pct[1]).all()  # no samples of that class
    m = confusion_metrics(cm, ["x", "y", "z"])
    assert m["acc"] == pytest.approx(14 / 20)
    assert m["bacc"] == pytest.approx((0.8 + 0.6) / 2)  # classes that occur
    assert m["precision/y"] == 0.0 and m["recall/y"] == 0.0  # zero_division=0
    assert m["precision/x"] == pytest.approx(8 / 9)


# ------------------------------------------------------------------ predictors
def cnn_task() -> ProprioClassificationTask:
    torch.manual_seed(0)
    task = ProprioClassificationTask(**LAYOUT)
    x, _ = labelled_windows(32)
    task.net.fit_normalisation(x)
    task.train()
    with torch.no_grad():
        task(x)  # non-trivial batch-norm statistics, so that eval mode matters
    return task.eval()


def boost_task() -> ProprioBaselineTask:
    task = ProprioBaselineTask(baseline_kwargs={"n_rounds": 30}, **LAYOUT)
    x, y = labelled_windows(90)
    task.fit_baseline([(x[:45], y[:45]), (x[45:], y[45:])])
    return task


BUILDERS = {"proprio_cnn": cnn_task, "proprio_adaboost": boost_task}


@pytest.fixture(scope="module", params=sorted(BUILDERS))
def exported(request, tmp_path_factory):
    task = BUILDERS[request.param]()
    predictor = task.build_predictor(json.dumps(predictor_meta(task.build_predictor())))
    out = tmp_path_factory.mktemp(request.param)
    report = export_predictor(predictor, out, examples=labelled_windows(8, seed=4)[0])
    loaded = {fmt: load_predictor(report["paths"][fmt])[0] for fmt in ("ts", "pt2")}
    return task, predictor, report, loaded


def test_predictor_parity_and_contract(exported):
    task, predictor, report, loaded = exported
    x, _ = labelled_windows(20, seed=9)
    with torch.no_grad():
        ref = task.predict_proba(x)
    assert ref.shape == (20, 3) and torch.allclose(ref.sum(1), torch.ones(20), atol=1e-5)
    for fmt, module in loaded.items():
        with torch.no_grad():
            got = module(x)
        assert got.dtype == torch.float32 and got.shape == (20, 3)
        assert (got - ref).abs().max() <= 1e-4, fmt
        meta = read_meta(report["paths"][fmt])
        assert meta["kind"] == "proprio" and meta["classes"] == CLASSES
        assert meta["channels"] == [{"name": c, "unit": u} for c, u in zip(CHANNELS, UNITS)]
        assert meta["rate_hz"] == 100.0 and meta["window_samples"] == T
        assert meta["window_s"] == pytest.approx(1.7)
        assert meta["input"]["shape"] == ["N", 7, T] and meta["output"]["shape"] == ["N", 3]


def test_learnable_classes_are_learnt_by_adaboost():
    task = boost_task()
    x, y = labelled_windows(60, seed=11)
    assert (task.predict_proba(x).argmax(1) == y).float().mean() >= 0.95


BAD = {
    "rank": (torch.zeros(7, T), r"rank-3 tensor \(N, C, T\) = \(N, 7, 170\), got rank 2"),
    "channels": (torch.zeros(2, 6, T), r"expected 7 channels \(imu.ax \[m/s\^2\], .*motors.cur_l \[A\]\), got 6"),
    "length": (torch.zeros(2, 7, 100), r"windows of 170 samples at 100 Hz, got 100 samples; cut or resample"),
    "dtype": (torch.zeros(2, 7, T, dtype=torch.float64), "expected float32 windows"),
    "nan": (torch.full((2, 7, T), float("nan")), "contains NaN or infinite values"),
}  # fmt: skip
BAD_PT2 = {
    "rank": (AssertionError, r"Guard failed: windows\.size\(\)"),
    "channels": (AssertionError, r"Guard failed: windows\.size\(\)\[1\] == 7"),
    "length": (AssertionError, rf"Guard failed: windows\.size\(\)\[2\] == {T}"),
    "dtype": (RuntimeError, "Tensor dtype mismatch! Expected: Float, Got: double"),
    "nan": (RuntimeError, "windows: contains NaN or infinite values"),
}


@pytest.mark.parametrize("case", sorted(BAD))
@pytest.mark.parametrize("fmt", ["eager", "ts"])
def test_bad_inputs_give_clear_errors(exported, case, fmt):
    _, predictor, _, loaded = exported
    module = predictor if fmt == "eager" else loaded["ts"]
    x, message = BAD[case]
    with pytest.raises(
        ValueError if fmt == "eager" else torch.jit.Error, match=f"windows: .*{message}"
    ):
        module(x)


@pytest.mark.parametrize("case", sorted(BAD_PT2))
def test_bad_inputs_to_the_pt2_program_fail_in_its_guards(exported, case):
    _, _, report, _ = exported
    error, message = BAD_PT2[case]
    program = torch.export.load(report["paths"]["pt2"]).module()  # not load_predictor's check
    with pytest.raises(error, match=message):
        program(BAD[case][0])


# ------------------------------------------------------------------ the baseline task
def test_baseline_task_equals_adaboost_on_fourier_features():
    """The task (windows in, its own Fourier module) against AdaBoost fitted directly on
    trav_nets.features.fourier_features and eq. 8 written out."""
    x, y = labelled_windows(90)
    task = boost_task()
    ref = baselines.AdaBoost(n_rounds=30).fit(fourier_features(x[:, :3].double()), y)
    xt, _ = labelled_windows(30, seed=5)
    l = torch.as_tensor(ref.decision_function(fourier_features(xt[:, :3].double())))  # noqa: E741
    expected = torch.exp(5.0 * l) / torch.exp(5.0 * l).sum(1, keepdim=True)
    assert torch.allclose(task.predict_proba(xt).double(), expected, atol=1e-5)


def test_adaboost_task_survives_a_class_missing_from_training():
    x, y = labelled_windows(60)
    task = ProprioBaselineTask(baseline_kwargs={"n_rounds": 10}, **LAYOUT)
    keep = y != 1
    task.fit_baseline([(x[keep], y[keep])])
    p = task.predict_proba(x)
    assert p.shape == (60, 3)
    assert p[:, 1].max() < p.max(1).values.min()  # never the most probable class


# ------------------------------------------------------------------ layout
class _Data:
    recordings_dir = "/recs"

    def __init__(self, **changes):
        self._layout = {**LAYOUT, **changes}
        self.aligned = None

    def layout(self):
        return self._layout

    def align_classes(self, classes):
        self.aligned = list(classes)


def test_task_adopts_the_data_layout_then_refuses_another():
    task = ProprioClassificationTask()
    assert task.net is None and task.adopt_layout(_Data())
    assert task.net.n_channels == 7 and task.hparams.classes == CLASSES
    with pytest.raises(
        ValueError, match=r"trained on channels=.*but data.recordings_dir=/recs gives"
    ):
        task.adopt_layout(_Data(channels=CHANNELS[::-1]))
    with pytest.raises(ValueError, match=r"trained at rate_hz=100.0.*gives rate_hz=50.0"):
        task.adopt_layout(_Data(rate_hz=50.0))
    with pytest.raises(ValueError, match=r"holds classes \['mud'\] it does not know"):
        task.adopt_layout(_Data(classes=["grass", "mud"]))
    subset = _Data(classes=["gravel"])
    assert not task.adopt_layout(subset) and subset.aligned == CLASSES


def test_baseline_task_names_missing_feature_channels():
    with pytest.raises(ValueError, match=r"feature_channels: \['imu.az'\] not among"):
        ProprioBaselineTask(**{**LAYOUT, "channels": ["imu.ax", "imu.ay", "x", "y", "z", "u", "v"]})
