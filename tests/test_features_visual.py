"""Image-patch features of Sarvadevabhatla and TNUD against independent references: per-pixel numpy
colour conversions, OpenCV / scikit-image (HSV, CIELAB L*, multi-level Otsu), scikit-learn's
KMeans, scipy.ndimage (convolution, erosion), PIL's bicubic resize, hand-written numpy loops
(blocks, box counting) and closed forms (fractal dimension of a square and a line). Real
photos are the textures and pictures bundled with scikit-image (no download)."""

import math

import cv2
import numpy as np
import pytest
import scipy.ndimage
import scipy.stats
import skimage.color
import skimage.data
import skimage.filters
import torch
from PIL import Image
from sklearn.cluster import KMeans
from sklearn.metrics import adjusted_rand_score

from trav_nets.features import (
    SARVADEVABHATLA_VISUAL_FEATURE_NAMES,
    batched_kmeans,
    border_image,
    box_counting_dimension,
    box_counts,
    contrast_distance_map,
    contrast_distance_maps,
    doog_bank,
    doog_feature_names,
    doog_features,
    doog_kernel,
    doog_responses,
    fused_contrast_distance,
    grey_levels,
    histogram_features,
    kmeans_colour_features,
    multilevel_otsu_thresholds,
    normalised_colour,
    resize_bicubic,
    rgb_to_hsi,
    rgb_to_hsv,
    sarvadevabhatla_visual_features,
    sfta_binary_images,
    sfta_feature_names,
    sfta_features,
    srgb_to_lightness,
    tnud_decision,
    tnud_is_uniform,
)

# ----------------------------------------------------------------------------- photos


def _rgb(name: str) -> np.ndarray:
    im = getattr(skimage.data, name)()
    return np.repeat(im[..., None], 3, axis=-1) if im.ndim == 2 else im[..., :3]


def photo_patches(name: str, size: int = 64, n: int = 4, step: int = 97) -> np.ndarray:
    """(n, size, size, 3) uint8 patches cut along the diagonal of a bundled skimage photo."""
    im = _rgb(name)
    out = []
    for i in range(n):
        y = (37 + i * step) % (im.shape[0] - size)
        x = (11 + i * step * 2) % (im.shape[1] - size)
        out.append(im[y : y + size, x : x + size])
    return np.stack(out)


def to_torch(patches: np.ndarray) -> torch.Tensor:
    """(N, H, W, 3) numpy -> (N, 3, H, W) tensor (same dtype)."""
    return torch.from_numpy(np.ascontiguousarray(patches.transpose(0, 3, 1, 2)))


# ----------------------------------------------------------------------------- colour spaces


def hsi_reference(rgb: np.ndarray) -> np.ndarray:
    """Per-pixel Gonzalez & Woods HSI (arccos form), float64 (..., 3) in [0, 1]."""
    out = np.zeros(rgb.shape, dtype=np.float64)
    for idx in np.ndindex(rgb.shape[:-1]):
        r, g, b = (float(v) for v in rgb[idx])
        total = r + g + b
        num = 0.5 * ((r - g) + (r - b))
        den = math.sqrt((r - g) ** 2 + (r - b) * (g - b))
        if den == 0:
            h = 0.0
        else:
            theta = math.acos(max(-1.0, min(1.0, num / den)))
            h = theta if b <= g else 2 * math.pi - theta
            h /= 2 * math.pi
        s = 0.0 if total == 0 else 1.0 - 3.0 * min(r, g, b) / total
        out[idx] = (h % 1.0, s, total / 3.0)
    return out


def test_rgb_to_hsi_matches_per_pixel_arccos_reference():
    photo = photo_patches("coffee", size=24, n=2)
    special = np.array(
        [
            [[0, 0, 0], [255, 255, 255], [128, 128, 128], [255, 0, 0]],
            [[0, 255, 0], [0, 0, 255], [255, 255, 0], [200, 10, 250]],
        ],
        dtype=np.uint8,
    )[None]
    for patches in (photo, special):
        ours = rgb_to_hsi(to_torch(patches)).double().numpy().transpose(0, 2, 3, 1)
        ref = hsi_reference(patches.astype(np.float64) / 255.0)
        dh = np.abs(ours[..., 0] - ref[..., 0])
        assert np.minimum(dh, 1.0 - dh).max() < 1e-5  # hue is circular
        np.testing.assert_allclose(ours[..., 1:], ref[..., 1:], atol=2e-6)
    # pure red, green, blue sit at 0, 1/3, 2/3 of the hue circle
    ours = rgb_to_hsi(to_torch(special))[0, 0].numpy()
    np.testing.assert_allclose([ours[0, 3], ours[1, 0], ours[1, 1]], [0.0, 1 / 3, 2 / 3], atol=1e-6)


def test_rgb_to_hsv_matches_opencv_and_skimage():
    patches = np.concatenate([photo_patches("astronaut", 32, 2), photo_patches("chelsea", 32, 2)])
    ours = rgb_to_hsv(to_torch(patches)).numpy().transpose(0, 2, 3, 1)
    f = patches.astype(np.float32) / 255.0
    cv = np.stack([cv2.cvtColor(p, cv2.COLOR_RGB2HSV) for p in f])
    cv[..., 0] /= 360.0
    cv[..., 0][cv[..., 0] >= 1.0] -= 1.0
    np.testing.assert_allclose(ours, cv, atol=2e-5)
    np.testing.assert_allclose(ours, skimage.color.rgb2hsv(f), atol=2e-5)


def test_normalised_colour_is_the_eps_guarded_ratio_to_blue():
    p = torch.tensor([[[[0, 255]], [[51, 0]], [[255, 102]]]], dtype=torch.uint8)  # (1, 3, 1, 2)
    out = normalised_colour(p).numpy()[0, :, 0]
    e = 1 / 255
    np.testing.assert_allclose(out[:, 0], [(0 + e) / (1 + e), (0.2 + e) / (1 + e)], rtol=1e-6)
    np.testing.assert_allclose(out[:, 1], [(1 + e) / (0.4 + e), (0 + e) / (0.4 + e)], rtol=1e-6)


# ----------------------------------------------------------------------------- v1-v4


def v1_v4_reference(x: np.ndarray, slack: float | None = None) -> np.ndarray:
    """One channel's v1-v4 with numpy.histogram / scipy.stats.entropy; with ``slack``, bins
    are ``floor(10 x + slack)`` (values on an edge computed a hair below it go above)."""
    if slack is None:
        counts, _ = np.histogram(x, bins=10, range=(0.0, 1.0))
    else:
        counts = np.bincount(
            np.clip(np.floor(10 * x.ravel() + slack), 0, 9).astype(int), minlength=10
        )
    p = counts / x.size
    centres = (np.arange(10) + 0.5) / 10
    v1 = np.sum(p * centres)
    v2 = np.sqrt(np.sum(p * (centres - v1) ** 2))
    v3 = scipy.stats.entropy(p, base=2)
    _, edges = np.histogram(x, bins=5)
    v4 = (edges[:-1] + edges[1:]) / 2 if x.max() > x.min() else np.full(5, x.min())
    return np.concatenate([[v1, v2, v3], v4])


def test_histogram_features_match_numpy_histogram_and_scipy_entropy():
    rng = np.random.default_rng(3)
    x = rng.beta(2.0, 5.0, size=(3, 2, 20, 30))  # float64: no value sits on a bin edge
    ours = histogram_features(torch.from_numpy(x)).numpy().reshape(3, 2, 8)
    ref = np.array([[v1_v4_reference(x[i, c]) for c in range(2)] for i in range(3)])
    np.testing.assert_allclose(ours, ref, atol=1e-12)


def test_histogram_features_of_hsi_photo_channels_match_reference():
    patches = photo_patches("astronaut", 48, 3)
    ours = histogram_features(rgb_to_hsi(to_torch(patches))).numpy().reshape(3, 3, 8)
    hsi = hsi_reference(patches.astype(np.float64) / 255.0)
    ref = np.array(
        [[v1_v4_reference(hsi[i, ..., c], slack=4e-6) for c in range(3)] for i in range(3)]
    )
    np.testing.assert_allclose(ours, ref, atol=1e-5)


def test_histogram_features_closed_form_for_a_two_value_channel():
    x = torch.zeros(1, 1, 2, 2, dtype=torch.float64)
    x[0, 0, 0] = 0.93  # half the pixels in bin 9, half in bin 0
    v = histogram_features(x).numpy()[0]
    np.testing.assert_allclose(v[:3], [0.5, 0.45, 1.0], atol=1e-12)
    np.testing.assert_allclose(v[3:], 0.93 * (np.arange(5) + 0.5) / 5, atol=1e-12)


# ----------------------------------------------------------------------------- k-means


def test_batched_kmeans_recovers_the_partition_of_separated_blobs_like_sklearn():
    rng = np.random.default_rng(0)
    sets = []
    for _ in range(4):
        centres = rng.uniform(-10, 10, size=(3, 3))
        pts = np.concatenate(
            [c + 0.1 * rng.standard_normal((100 + 50 * j, 3)) for j, c in enumerate(centres)]
        )
        sets.append(rng.permutation(pts))
    x = torch.from_numpy(np.stack([s[:300] for s in sets]))
    centres, labels, inertia = batched_kmeans(x, 3, n_init=3, seed=1)
    for i in range(4):
        sk = KMeans(3, n_init=10, random_state=0).fit(x[i].numpy())
        assert adjusted_rand_score(sk.labels_, labels[i].numpy()) == 1.0
        assert inertia[i].item() == pytest.approx(sk.inertia_, rel=1e-6)
        d = np.abs(np.sort(centres[i].numpy(), axis=0) - np.sort(sk.cluster_centers_, axis=0))
        assert d.max() < 1e-6


def test_batched_kmeans_inertia_on_photo_patches_is_close_to_sklearn():
    patches = np.concatenate([photo_patches("coffee", 32, 3), photo_patches("astronaut", 32, 3)])
    pts = patches.reshape(len(patches), -1, 3).astype(np.float64) / 255.0
    _, _, inertia = batched_kmeans(torch.from_numpy(pts), 3, n_init=3, seed=0)
    sk = np.array([KMeans(3, n_init=10, random_state=0).fit(p).inertia_ for p in pts])
    ratio = inertia.numpy() / sk
    assert ratio.max() < 1.05
    assert ratio.mean() < 1.01
    assert ratio.min() > 1 - 1e-6  # scikit-learn's 10 restarts are at least as good


def test_batched_kmeans_same_seed_same_result_and_bad_k_raises():
    x = torch.rand(2, 50, 2, generator=torch.Generator().manual_seed(0))
    a = batched_kmeans(x, 4, seed=7)
    b = batched_kmeans(x, 4, seed=7)
    assert all(torch.equal(u, v) for u, v in zip(a, b))
    with pytest.raises(ValueError, match="k must be in"):
        batched_kmeans(x, 51)


def test_kmeans_colour_features_rank_centres_by_cluster_size():
    colours = np.array([[0.9, 0.1, 0.1], [0.1, 0.8, 0.2], [0.2, 0.2, 0.7]])
    counts = [30, 50, 20]  # green most, then red, then blue
    pix = np.concatenate([np.repeat(c[None], n, 0) for c, n in zip(colours, counts)])
    img = np.random.default_rng(1).permutation(pix).reshape(10, 10, 3)
    feats = kmeans_colour_features(torch.from_numpy(img.transpose(2, 0, 1)[None].copy()), 3)
    np.testing.assert_allclose(feats.numpy()[0], colours[[1, 0, 2]].reshape(-1), atol=1e-12)


# ----------------------------------------------------------------------------- DOOG


def doog_kernel_reference(sigma, theta, kind, elongation=3.0, truncate=3.0):
    offsets = {"even": [(-1, -1), (0, 2), (1, -1)], "odd": [(-0.5, 1), (0.5, -1)]}[kind]
    r = math.ceil(
        truncate * max(elongation * sigma, sigma) + max(abs(o) for o, _ in offsets) * sigma
    )
    k = np.zeros((2 * r + 1, 2 * r + 1))
    for off, weight in offsets:
        g = np.zeros_like(k)
        for row in range(2 * r + 1):
            for col in range(2 * r + 1):
                x, y = col - r, row - r
                u = x * math.cos(theta) - y * math.sin(theta)
                v = x * math.sin(theta) + y * math.cos(theta) - off * sigma
                g[row, col] = math.exp(
                    -(u * u) / (2 * (elongation * sigma) ** 2) - v * v / (2 * sigma**2)
                )
        k += weight * g / g.sum()
    return k


@pytest.mark.parametrize("kind", ["even", "odd"])
def test_doog_kernels_match_numpy_construction(kind):
    for sigma, theta in [(0.75, 0.0), (1.5, math.pi / 6), (2.0, 2 * math.pi / 3)]:
        ours = doog_kernel(sigma, theta, kind).numpy()
        ref = doog_kernel_reference(sigma, theta, kind)
        np.testing.assert_allclose(ours, ref, atol=1e-15)
        assert abs(ours.sum()) < 1e-12
        sym = 1 if kind == "even" else -1  # point symmetry about the centre
        np.testing.assert_allclose(ours[::-1, ::-1], sym * ours, atol=1e-15)


def test_default_doog_bank_is_six_orientations_by_five_scales():
    bank = doog_bank()
    assert len(bank) == 5 and all(s.shape[0] == 6 for s in bank)
    assert len(doog_feature_names()) == 30 == len(set(doog_feature_names()))


def test_doog_responses_match_scipy_convolve_on_a_photo():
    patches = np.concatenate([photo_patches("brick", 48, 1), photo_patches("coffee", 48, 1)])
    ours = doog_responses(to_torch(patches), sigmas_px=(1.0, 2.0), kind="odd").double().numpy()
    grey = patches.astype(np.float64).mean(-1) / 255.0
    kernels = [k.numpy() for s in doog_bank((1.0, 2.0), kind="odd") for k in s]
    for i in range(2):
        for f, k in enumerate(kernels):
            ref = scipy.ndimage.convolve(grey[i], k, mode="nearest")
            np.testing.assert_allclose(ours[i, f], ref, atol=2e-6)
    feats = doog_features(to_torch(patches), sigmas_px=(1.0, 2.0), kind="odd").numpy()
    np.testing.assert_allclose(feats, np.abs(ours).mean(axis=(2, 3)), rtol=1e-5)


def test_doog_even_filters_respond_most_to_bars_along_their_orientation():
    rows = np.arange(64)
    stripes = (np.sin(2 * np.pi * rows / 6.0)[:, None] * np.ones((1, 64)) + 1) / 2  # along x
    x = torch.from_numpy(np.stack([stripes, stripes.T]))[:, None]
    f = doog_features(x).numpy().reshape(2, 5, 6)  # (patch, scale, orientation)
    assert (f[0].argmax(-1) == 0).all()  # horizontal bars: theta = 0
    assert (f[1].argmax(-1) == 3).all()  # vertical bars: theta = 90 degrees


# ----------------------------------------------------------------------------- Sarvadevabhatla vector


def test_sarvadevabhatla_vector_has_table2_counts_and_matches_its_parts():
    patches = to_torch(photo_patches("rocket", 32, 3))
    feats = sarvadevabhatla_visual_features(patches, batch_size=2)
    names = SARVADEVABHATLA_VISUAL_FEATURE_NAMES
    assert feats.shape == (3, 114) and len(names) == 114 == len(set(names))
    groups = [
        ("r_", 24),
        ("kmeans_rgb_", 9),
        ("kmeans_ratio_", 18),
        ("hue_", 24),
        ("kmeans_hsv_", 9),
        ("doog_", 30),
    ]
    start = 0
    for prefix, count in groups:
        block = names[start : start + count]
        assert block[0].startswith(prefix) and len(block) == count
        start += count
    p = patches.numpy().transpose(0, 2, 3, 1).astype(np.float64) / 255.0
    ref_rgb = np.array([[v1_v4_reference(p[i, ..., c]) for c in range(3)] for i in range(3)])
    np.testing.assert_allclose(feats[:, :24].numpy(), ref_rgb.reshape(3, 24), atol=1e-5)
    assert torch.isfinite(feats).all()
    with pytest.raises(ValueError, match="3 channels"):
        sarvadevabhatla_visual_features(torch.zeros(1, 4, 8, 8))


# ----------------------------------------------------------------------------- TNUD contrast


def test_lightness_matches_skimage_rgb2lab():
    im = np.concatenate([photo_patches("coffee", 40, 2), photo_patches("chelsea", 40, 2)])
    ref = skimage.color.rgb2lab(im)[..., 0]
    # scikit-image rounds the CIE constants (0.008856, 7.787): 4e-5 of L* in the darks
    np.testing.assert_allclose(srgb_to_lightness(to_torch(im))[:, 0].numpy(), ref, atol=1e-4)
    f = to_torch(im).double() / 255.0
    np.testing.assert_allclose(srgb_to_lightness(f)[:, 0].numpy(), ref, atol=1e-4)


def contrast_distance_reference(rgb: np.ndarray, w: int) -> np.ndarray:
    """(H, W) eq. 4 by explicit blocks: skimage L*, np.std over each edge-padded block."""
    lab = skimage.color.rgb2lab(rgb)[..., 0]
    c_img = lab.std() / max(lab.mean(), 1.0)
    lo, hi = (w - 1) // 2, w // 2
    padded = np.pad(lab, ((lo, hi), (lo, hi)), mode="edge")
    out = np.zeros_like(lab)
    for y in range(lab.shape[0]):
        for x in range(lab.shape[1]):
            block = padded[y : y + w, x : x + w]
            out[y, x] = abs(c_img - block.std() / max(block.mean(), 1.0))
    return out


@pytest.mark.parametrize("w", [1, 6, 7, 16])
def test_contrast_distance_map_at_scale_one_matches_explicit_blocks(w):
    im = photo_patches("astronaut", 40, 1)[0][:, :33]
    ref = contrast_distance_reference(im, w)
    x = to_torch(im[None])
    ours64 = contrast_distance_map(x.double() / 255, 1.0, block_size_px=w)[0, 0].numpy()
    np.testing.assert_allclose(ours64, ref, atol=2e-5)  # skimage's rounded CIE constants
    # uint8 runs in float32: E[x^2] - E[x]^2 over a block keeps about 1e-4 of a unit
    ours32 = contrast_distance_map(x, 1.0, block_size_px=w)[0, 0].numpy()
    np.testing.assert_allclose(ours32, ref, atol=5e-4)


def test_multiscale_maps_and_fusion_match_pil_resize_reference():
    im = photo_patches("coffee", 64, 1)[0][:, :56]
    maps = contrast_distance_maps(to_torch(im[None]).double() / 255, block_size_px=5)
    assert maps.shape == (1, 3, 64, 56)
    ref = []
    for s in (1.0, 0.5, 0.25):
        h, w = round(64 * s), round(56 * s)
        f = im.astype(np.float32) / 255.0
        small = np.stack(
            [
                np.asarray(Image.fromarray(f[..., c], mode="F").resize((w, h), Image.BICUBIC))
                for c in range(3)
            ],
            -1,
        )
        cd = contrast_distance_reference(np.clip(small, 0, 1).astype(np.float64), 5)
        ref.append(cv2.resize(cd, (56, 64), interpolation=cv2.INTER_LINEAR))
    ref = np.stack(ref)
    np.testing.assert_allclose(maps[0].numpy(), ref, atol=2e-4)
    np.testing.assert_allclose(fused_contrast_distance(maps)[0].numpy(), ref.max(0), atol=2e-4)


def test_resize_bicubic_matches_pil_for_float_and_8_bit_images():
    im = photo_patches("rocket", 64, 1)[0][:, :50]
    x = to_torch(im[None])
    for s in (0.5, 0.25):
        h, w = round(64 * s), round(50 * s)
        ref8 = np.asarray(Image.fromarray(im).resize((w, h), Image.BICUBIC)).astype(int)
        ours8 = resize_bicubic(x, s)[0].numpy().transpose(1, 2, 0)
        assert ours8.dtype == np.uint8 and np.abs(ours8 - ref8).max() <= 1  # rounding
        f = im.astype(np.float32) / 255.0
        ref = [
            np.asarray(Image.fromarray(f[..., c], mode="F").resize((w, h), Image.BICUBIC))
            for c in range(3)
        ]
        ours = resize_bicubic(x.float() / 255, s)[0].numpy()
        np.testing.assert_allclose(ours, np.clip(np.stack(ref), 0, 1), atol=1e-6)


def test_tnud_marks_a_dark_stone_on_even_ground_non_uniform():
    rng = np.random.default_rng(0)
    ground = np.clip(0.55 + 0.02 * rng.standard_normal((2, 64, 64, 3)), 0, 1)
    ground[1, 24:36, 28:40] = 0.05  # a dark stone in the second patch
    x = torch.from_numpy(ground.transpose(0, 3, 1, 2).copy())
    assert tnud_is_uniform(x).tolist() == [True, False]
    assert tnud_is_uniform(x, threshold=10.0).tolist() == [True, True]
    fused = torch.tensor([[[0.0, 0.6], [0.1, 0.2]]])
    assert tnud_decision(fused).tolist() == [False]
    assert tnud_decision(fused, max_fraction=0.25).tolist() == [True]


# ----------------------------------------------------------------------------- TNUD SFTA


def grey_patches(n: int = 3, size: int = 48) -> torch.Tensor:
    p = np.concatenate(
        [photo_patches("gravel", size, n, step=61), photo_patches("coffee", size, n)]
    )
    return grey_levels(to_torch(p))


@pytest.mark.parametrize("nt", [1, 2, 3])
def test_multilevel_otsu_matches_skimage_threshold_multiotsu(nt):
    grey = grey_patches()
    ours = multilevel_otsu_thresholds(grey, nt).numpy()
    for i, g in enumerate(grey.numpy().astype(np.uint8)):
        ref = skimage.filters.threshold_multiotsu(g, classes=nt + 1)
        np.testing.assert_array_equal(ours[i], ref)


def test_multilevel_otsu_with_many_thresholds_matches_skimage_on_few_levels():
    g = grey_patches(2, 32)
    lo = g.flatten(1).amin(-1)[:, None, None]
    hi = g.flatten(1).amax(-1)[:, None, None]
    few = 40 + torch.round(21.0 * (g - lo) / (hi - lo)).long()  # 22 levels: skimage stays quick
    ours = multilevel_otsu_thresholds(few, 5).numpy()
    for i, im in enumerate(few.numpy().astype(np.uint8)):
        ref = skimage.filters.threshold_multiotsu(im, classes=6)
        np.testing.assert_array_equal(
            np.digitize(im, ours[i], right=True), np.digitize(im, ref, right=True)
        )


def test_sfta_of_flat_and_two_level_patches_has_sorted_thresholds_and_empty_images():
    g = torch.full((2, 16, 16), 90, dtype=torch.long)
    g[1, :, 8:] = 200
    t = multilevel_otsu_thresholds(g, 3)
    assert (t.diff(dim=1) >= 0).all()
    assert t[1, 0].item() == 90 and t[1, -1].item() == 200
    f = sfta_features(g[:, None].to(torch.uint8), n_thresholds=3).view(2, 6, 3)
    assert torch.isfinite(f).all()
    assert f[0, :, 2].sum() == 0  # a flat patch: nothing above any threshold
    assert f[1, 0, 1:].tolist() == [200.0, 128.0]  # (90, 200]: the right half
    assert f[1, 0, 0].item() == pytest.approx(1.0, abs=0.15)  # its border: one straight line


def test_grey_levels_are_bt601_luma():
    p = photo_patches("astronaut", 16, 2)
    ref = np.round(p.astype(np.float64) @ np.array([0.299, 0.587, 0.114]))
    ours = grey_levels(to_torch(p)).numpy()
    assert np.abs(ours - ref).max() <= 1 and (ours == ref).mean() > 0.99  # halves may differ
    cv = np.stack([cv2.cvtColor(q, cv2.COLOR_RGB2GRAY) for q in p])
    assert np.abs(ours - cv).max() <= 1
    f = grey_levels(to_torch(p).double() / 255).numpy()
    assert np.abs(f - ref).max() <= 1 and (f == ref).mean() > 0.99


def test_sfta_binary_images_follow_eq7():
    grey = torch.tensor([[[0, 10, 20, 30, 40]]])
    t = torch.tensor([[10, 25]])
    b = sfta_binary_images(grey, t)[0, :, 0].int().tolist()
    # {t, n_l} pairs: (10, 40], (25, 40]; contiguous pairs of T u {40}: (10, 25], (25, 40]
    assert b == [[0, 0, 1, 1, 1], [0, 0, 0, 1, 1], [0, 0, 1, 0, 0], [0, 0, 0, 1, 1]]


def test_border_image_matches_scipy_binary_erosion():
    rng = np.random.default_rng(2)
    b = scipy.ndimage.binary_opening(
        rng.random((2, 3, 30, 41)) > 0.45, structure=np.ones((1, 1, 2, 2))
    )
    ours = border_image(torch.from_numpy(b)).numpy()
    for idx in np.ndindex(b.shape[:2]):
        eroded = scipy.ndimage.binary_erosion(b[idx], structure=np.ones((3, 3)), border_value=1)
        np.testing.assert_array_equal(ours[idx], b[idx] & ~eroded)


def box_counts_reference(img: np.ndarray) -> list[int]:
    side = 2 ** math.ceil(math.log2(max(img.shape)))
    pad = np.zeros((side, side), dtype=bool)
    pad[: img.shape[0], : img.shape[1]] = img
    out, s = [], 1
    while s <= side:
        n = 0
        for y in range(0, side, s):
            for x in range(0, side, s):
                n += bool(pad[y : y + s, x : x + s].any())
        out.append(n)
        s *= 2
    return out


def test_box_counts_and_dimension_match_numpy_loop_and_polyfit():
    rng = np.random.default_rng(4)
    b = rng.random((1, 3, 20, 27)) > 0.9
    counts, sizes = box_counts(torch.from_numpy(b))
    dims = box_counting_dimension(torch.from_numpy(b)).numpy()
    for k in range(3):
        ref = box_counts_reference(b[0, k])
        assert counts[0, k].tolist() == ref
        slope = np.polyfit(np.log(1.0 / sizes.numpy()), np.log(ref), 1)[0]
        assert dims[0, k] == pytest.approx(slope, abs=1e-12)


def test_box_dimension_closed_forms_square_line_point_empty():
    b = torch.zeros(1, 4, 64, 64, dtype=torch.bool)
    b[0, 0] = True  # filled square: N(s) = (64 / s)^2
    b[0, 1, 10, :] = True  # full-width line: N(s) = 64 / s
    b[0, 2, 5, 7] = True  # one point: N(s) = 1
    d = box_counting_dimension(b)[0].numpy()
    np.testing.assert_allclose(d, [2.0, 1.0, 0.0, 0.0], atol=1e-12)
    yy, xx = np.mgrid[:256, :256]
    disk = torch.from_numpy(((yy - 128) ** 2 + (xx - 128) ** 2 < 90**2)[None, None])
    # a circle: about 1 (the coarsest boxes, all full, pull the slope up a little)
    assert 1.0 < box_counting_dimension(border_image(disk)).item() < 1.2


def sfta_reference(g: np.ndarray, nt: int) -> np.ndarray:
    """SFTA of one grey patch: skimage thresholds, numpy masks, scipy borders, numpy boxes."""
    t = list(skimage.filters.threshold_multiotsu(g.astype(np.uint8), classes=nt + 1))
    top = int(g.max())
    pairs = [(ti, top) for ti in t] + list(zip(t, t[1:] + [top]))
    out = []
    for lo, hi in pairs:
        region = (g > lo) & (g <= hi)
        border = region & ~scipy.ndimage.binary_erosion(region, np.ones((3, 3)), border_value=1)
        counts = box_counts_reference(border)
        sizes = 2.0 ** np.arange(len(counts))
        d = np.polyfit(np.log(1 / sizes), np.log(counts), 1)[0] if counts[0] else 0.0
        out += [d, g[region].mean() if region.any() else 0.0, region.sum()]
    return np.array(out)


def test_sfta_features_match_per_patch_reference():
    p = np.concatenate([photo_patches("grass", 40, 2), photo_patches("astronaut", 40, 2)])
    ours = sfta_features(to_torch(p), n_thresholds=3).numpy()
    q = p.astype(np.int64)
    grey = (299 * q[..., 0] + 587 * q[..., 1] + 114 * q[..., 2] + 500) // 1000
    ref = np.stack([sfta_reference(g, 3) for g in grey])
    assert ours.shape == (4, 18) == (4, len(sfta_feature_names(3)))
    np.testing.assert_allclose(ours, ref, rtol=1e-9, atol=1e-9)
    dims = sfta_features(to_torch(p), n_thresholds=3, fractal_only=True).numpy()
    np.testing.assert_allclose(dims, ref[:, 0::3], atol=1e-9)
    assert sfta_features(to_torch(p[:1])).shape == (1, 48)  # default n_t = 8: 6 n_t


def test_visual_inputs_with_wrong_shape_or_dtype_raise_naming_the_argument():
    with pytest.raises(ValueError, match="rgb_to_hsi: patches must be a"):
        rgb_to_hsi(torch.zeros(3, 8, 8))
    with pytest.raises(ValueError, match="uint8 or floating"):
        srgb_to_lightness(torch.zeros(1, 3, 8, 8, dtype=torch.int32))
    with pytest.raises(ValueError, match="scales must be in"):
        contrast_distance_maps(torch.zeros(1, 3, 8, 8), scales=(2.0,))
    with pytest.raises(ValueError, match="stats_on"):
        sfta_features(torch.zeros(1, 1, 8, 8), stats_on="edges")
    with pytest.raises(ValueError, match="grey must be an integer"):
        multilevel_otsu_thresholds(torch.zeros(1, 8, 8))
