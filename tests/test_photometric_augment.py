"""Photometric and scale augmentation of RGB patches (trav_nets.data_modules.augment)."""

import cv2
import numpy as np
import pytest
import torch
from torchvision import tv_tensors
from torchvision.transforms.v2 import functional as TF

from trav_nets.data_modules.augment import (
    RandomCastShadow,
    RandomExposure,
    RandomIlluminant,
    RandomMirror,
    RandomZoom,
    cast_shadow,
    flatten_shading,
    paste_borders,
    photometric_augmentation,
    zoom,
)


def patches(n: int = 2, h: int = 40, w: int = 56, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return torch.randint(0, 256, (n, 3, h, w), dtype=torch.uint8, generator=g)


def off(**kwargs):
    """Everything off except ``kwargs``."""
    args = dict(brightness=0, contrast=0, saturation=0, hue=0, shadow_p=0, scale=None)
    args["shadow_strength"] = (0.0, 0.0)
    args.update(illuminant=0.0, shadow_tint=0.0, shadow_stripe_p=0.0, mirror_p=0.0)
    return photometric_augmentation(**{**args, **kwargs})


@pytest.mark.parametrize("layout", ["chw_uint8", "nchw_uint8", "chw_float", "nchw_float"])
def test_all_strengths_zero_is_the_identity(layout):
    x = patches(3)
    x = x if layout.endswith("uint8") else x.float() / 255
    x = x[0] if layout.startswith("chw") else x
    t = off(shadow_p=1.0)  # a shadow of strength 0 changes nothing either
    for seed in range(3):
        torch.manual_seed(seed)
        y = t(x)
        assert y.dtype == x.dtype and torch.equal(y, x)


def _numpy_mask(h, w, angle, point, edge):
    y, x = np.mgrid[0:h, 0:w].astype(np.float64)
    d = (x - point[0]) * np.cos(angle) + (y - point[1]) * np.sin(angle)
    return np.clip(0.5 + d / max(edge, 1e-6), 0, 1)


def test_shadow_darkens_the_analytic_half_plane_by_a_factor_in_range():
    torch.manual_seed(0)
    lo, hi = 0.3, 0.6
    shadow = RandomCastShadow(p=1.0, strength=(lo, hi))
    x = 0.2 + 0.8 * torch.rand(6, 3, 48, 64)
    params = shadow.make_params([x])
    y = shadow.transform(x, params)
    strengths = []
    for i, s in enumerate(params["shadows"]):
        r, g, b = s["strength"]
        assert lo <= r <= hi and r == g == b, "no tint: one strength for the three channels"
        assert s["stripe_px"] == 0.0
        strengths.append(r)
        mask = _numpy_mask(48, 64, s["angle_rad"], s["point_xy"], s["edge_px"])
        ref = x[i].numpy() * (1 - r * mask)
        np.testing.assert_allclose(y[i].numpy(), ref, atol=1e-6)
    assert len(set(strengths)) == 6, "each image draws its own shadow"


def test_shadow_with_hard_edge_leaves_part_of_the_image_unchanged():
    lo, hi = 0.4, 0.5
    shadow = RandomCastShadow(p=1.0, strength=(lo, hi), edge_fraction=0.0)
    x = torch.full((3, 40, 40), 200, dtype=torch.uint8)
    for seed in range(10):
        torch.manual_seed(seed)
        ratio = shadow(x).float() / 200.0
        lit = ratio == 1.0
        dark = ratio < 1.0
        assert lit.any() and dark.any()
        # fully shadowed pixels: 200 (1 - s) rounded, s in [lo, hi]
        assert 1 - hi - 0.5 / 200 <= float(ratio.min()) <= 1 - lo + 0.5 / 200


def test_tinted_shadow_removes_a_different_fraction_per_channel_within_the_tint():
    torch.manual_seed(1)
    s0, tint = 0.6, 0.25
    shadow = RandomCastShadow(p=1.0, strength=(s0, s0), edge_fraction=0.0, tint=tint)
    x = torch.full((8, 3, 32, 32), 0.8)
    params = shadow.make_params([x])
    y = shadow.transform(x, params)
    spreads = []
    for i, s in enumerate(params["shadows"]):
        # the darkest pixel of each channel: 0.8 (1 - s_c), s_c within s0 (1 +- tint)
        darkest = y[i].amin(dim=(1, 2)).numpy()
        removed = 1.0 - darkest / 0.8
        np.testing.assert_allclose(removed, s["strength"], atol=1e-6)
        assert np.all(removed >= s0 * (1 - tint) - 1e-6)
        assert np.all(removed <= s0 * (1 + tint) + 1e-6)
        spreads.append(np.ptp(removed))
    assert max(spreads) > 0.05, "the channels get different strengths"


def test_stripe_shadow_darkens_only_the_band_between_two_parallel_lines():
    h = w = 64
    angle, point, width = 0.3, (20.0, 30.0), 12.0
    x = torch.ones(3, h, w)
    shadow = RandomCastShadow(p=1.0, strength=(0.5, 0.5))
    params = {
        "shadows": [
            {
                "strength": (0.5, 0.5, 0.5),
                "angle_rad": angle,
                "point_xy": point,
                "edge_px": 0.0,
                "stripe_px": width,
            }
        ]
    }
    y = shadow.transform(x[None], params)[0, 0].numpy()
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    d = (xx - point[0]) * np.cos(angle) + (yy - point[1]) * np.sin(angle)
    inside, outside = (d > 0.5) & (d < width - 0.5), (d < -0.5) | (d > width + 0.5)
    np.testing.assert_allclose(y[inside], 0.5)
    np.testing.assert_allclose(y[outside], 1.0)
    assert inside.sum() > 10 * width and outside.sum() > inside.sum()


def _discrete_gaussian_gain(sigma: float, radius: int, omega: float) -> float:
    """Gain of the normalised sampled Gaussian kernel on a sinusoid of angular frequency
    ``omega`` (rad/pixel): sum_j k_j cos(omega j) / sum_j k_j."""
    j = np.arange(-radius, radius + 1, dtype=np.float64)
    k = np.exp(-0.5 * (j / sigma) ** 2)
    return float((k * np.cos(omega * j)).sum() / k.sum())


@pytest.mark.parametrize("amount", [0.0, 0.4, 1.0])
def test_flatten_shading_scales_a_sinusoidal_log_detail_by_the_closed_form_gain(amount):
    # L = log(I + e) = log(0.4) + A sin(omega x): the blur keeps g A sin (g: the sampled
    # kernel's gain), so the result's log detail is (1 - amount (1 - g)) A sin
    h, w, sigma, period, amp = 40, 96, 3.0, 8.0, 0.3
    omega = 2 * np.pi / period
    x = np.arange(w, dtype=np.float64)
    log_i = np.log(0.4) + amp * np.sin(omega * x)[None, :].repeat(h, 0)
    image = torch.from_numpy(np.exp(log_i) - 1 / 255).float()[None].repeat(3, 1, 1)
    out = flatten_shading(image, amount, sigma)
    g = _discrete_gaussian_gain(sigma, int(np.ceil(3 * sigma)), omega)
    expected = np.log(0.4) + (1 - amount * (1 - g)) * amp * np.sin(omega * x)
    inner = slice(16, w - 16)  # away from the reflected borders
    got = np.log(out[0].numpy().astype(np.float64) + 1 / 255)
    np.testing.assert_allclose(
        got[:, inner], np.broadcast_to(expected, (h, w))[:, inner], atol=2e-5
    )


def test_cast_shadow_through_the_flatten_path_with_nothing_flattened_matches_the_plain_one():
    x = patches(1, 32, 48)[0]
    mask = torch.from_numpy(_numpy_mask(32, 48, 0.7, (20.0, 15.0), 6.0)).float()
    a = cast_shadow(x, mask, 0.5)
    b = cast_shadow(x, mask, 0.5, flatten=1e-12)  # the flatten path with nothing flattened
    assert a.dtype == b.dtype == torch.uint8
    assert int((a.int() - b.int()).abs().max()) <= 1  # one rounding apart at most


def test_whole_shadow_darkens_every_pixel_and_flattens_its_detail():
    torch.manual_seed(4)
    shadow = RandomCastShadow(p=1.0, strength=(0.5, 0.5), whole_p=1.0, flatten=(1.0, 1.0))
    x = 0.2 + 0.6 * torch.rand(3, 3, 40, 40)
    params = shadow.make_params([x])
    assert all(s["whole"] and s["flatten"] == 1.0 for s in params["shadows"])
    y = shadow.transform(x, params)
    # flatten 1: exp(blur(log(x + e))) - e, then half the light everywhere
    for i in range(3):
        ref = (flatten_shading(x[i], 1.0, 6.0) * 0.5).numpy()
        np.testing.assert_allclose(y[i].numpy(), ref, atol=1e-6)
    detail = lambda t: float((t - t.mean(dim=(-1, -2), keepdim=True)).std())  # noqa: E731
    assert detail(y) < 0.25 * detail(0.5 * x), "the fine detail is mostly gone"


def test_shadows_without_whole_or_flatten_draw_the_same_random_numbers_as_before():
    x = torch.zeros(5, 3, 16, 16)
    torch.manual_seed(7)
    RandomCastShadow(p=1.0).make_params([x])
    after_new = torch.rand(3)
    torch.manual_seed(7)
    torch.rand(5, 11)  # what a shadow drew before whole_p and flatten existed
    np.testing.assert_array_equal(after_new.numpy(), torch.rand(3).numpy())
    torch.manual_seed(7)
    RandomCastShadow(p=1.0, whole_p=0.5).make_params([x])
    assert not torch.equal(torch.rand(3), after_new), "the options draw their own numbers"


def test_whole_shadows_come_with_the_asked_probability_and_never_as_stripes():
    torch.manual_seed(5)
    params = RandomCastShadow(p=1.0, whole_p=0.3, stripe_p=0.5).make_params(
        [torch.zeros(4000, 3, 8, 8)]
    )["shadows"]
    whole = np.array([s["whole"] for s in params])
    stripe = np.array([s["stripe_px"] > 0 for s in params])
    assert not (whole & stripe).any()
    # P(whole) = (1 - stripe_p) whole_p = 0.15; 4000 draws: sd 0.0056
    assert abs(whole.mean() - 0.15) < 0.025


def test_stripe_probability_one_gives_stripes_of_the_asked_widths():
    torch.manual_seed(2)
    shadow = RandomCastShadow(p=1.0, stripe_p=1.0, stripe_width=(0.2, 0.3))
    params = shadow.make_params([torch.zeros(20, 3, 40, 50)])
    widths = [s["stripe_px"] / 40 for s in params["shadows"]]
    assert all(0.2 <= v <= 0.3 for v in widths) and len(set(widths)) == 20


def test_illuminant_multiplies_each_channel_by_its_gain_and_saturates_at_255():
    torch.manual_seed(3)
    t = RandomIlluminant(log_gain=0.2)
    x = patches(5)
    params = t.make_params([x])
    y = t.transform(x, params)
    for i, g in enumerate(params["gains"]):
        assert all(np.exp(-0.2) - 1e-6 <= v <= np.exp(0.2) + 1e-6 for v in g)
        ref = np.clip(np.round(x[i].numpy() * np.asarray(g)[:, None, None]), 0, 255)
        np.testing.assert_array_equal(y[i].numpy(), ref.astype(np.uint8))
    gains = np.asarray(params["gains"])
    assert np.ptp(gains[:, 0]) > 0.05 and np.ptp(gains, axis=1).max() > 0.05


def test_exposure_multiplies_all_channels_by_one_gain_and_saturates_at_255():
    torch.manual_seed(4)
    t = RandomExposure(stops=(-1.5, 1.0))
    x = patches(6)
    params = t.make_params([x])
    y = t.transform(x, params)
    for i, g in enumerate(params["gains"]):
        assert 2.0**-1.5 - 1e-6 <= g <= 2.0 + 1e-6
        ref = np.clip(np.round(x[i].numpy().astype(np.float64) * g), 0, 255)
        np.testing.assert_array_equal(y[i].numpy(), ref.astype(np.uint8))
    xf = x.float() / 255
    yf = t.transform(xf, params)
    for i, g in enumerate(params["gains"]):
        np.testing.assert_allclose(yf[i].numpy(), np.clip(xf[i].numpy() * g, 0, 1), atol=1e-6)


def test_exposure_stops_are_uniform_in_log2_gain():
    torch.manual_seed(9)
    gains = np.asarray(
        RandomExposure((-1.0, 1.0)).make_params([torch.zeros(4000, 3, 4, 4)])["gains"]
    )
    u = np.log2(gains)
    assert u.min() >= -1.0 - 1e-6 and u.max() <= 1.0 + 1e-6
    # uniform on [-1, 1]: mean 0 (sd of the mean 0.0091), a quarter below -0.5 (sd 0.0068)
    assert abs(u.mean()) < 0.04
    assert abs((u < -0.5).mean() - 0.25) < 0.03


def test_exposure_off_adds_no_step_so_the_default_pipeline_is_unchanged():
    def names(**kwargs):
        return [type(t).__name__ for t in photometric_augmentation(**kwargs).transforms]

    assert "RandomExposure" not in names()
    on = names(exposure_stops=(-1.0, 1.0))
    assert on.count("RandomExposure") == 1
    assert [n for n in on if n != "RandomExposure"] == names()
    # after the colour jitter (which may brighten), before the illuminant and the shadows
    assert on.index("ColorJitter") < on.index("RandomExposure") < on.index("RandomIlluminant")


def test_shadow_probability_zero_changes_nothing():
    torch.manual_seed(0)
    x = patches(4)
    assert torch.equal(RandomCastShadow(p=0.0, strength=(0.5, 0.9))(x), x)


def test_brightness_matches_torchvision_adjust_brightness():
    t = off(brightness=0.5)
    x = 0.6 * torch.rand(3, 32, 32) + 0.01  # no clipping at 1.5 x
    u8 = patches(1)[0]
    factors = []
    for seed in range(5):
        torch.manual_seed(seed)
        y = t(x)
        f = float(np.median((y / x).numpy()))
        factors.append(f)
        assert 0.5 <= f <= 1.5
        np.testing.assert_allclose(y.numpy(), np.clip(x.numpy() * f, 0, 1), atol=1e-5)
        np.testing.assert_allclose(y.numpy(), TF.adjust_brightness(x, f).numpy(), atol=1e-5)
        jitter = t.transforms[0]
        params = jitter.make_params([u8])
        got = jitter.transform(u8, params)
        assert torch.equal(got, TF.adjust_brightness(u8, params["brightness_factor"]))
    assert max(factors) - min(factors) > 0.05


def test_deterministic_under_manual_seed():
    t = photometric_augmentation()
    x = patches(1)[0]
    torch.manual_seed(7)
    a = [t(x) for _ in range(3)]
    torch.manual_seed(7)
    b = [t(x) for _ in range(3)]
    assert all(torch.equal(p, q) for p, q in zip(a, b))
    assert not torch.equal(a[0], a[1])
    assert a[0].shape == x.shape and a[0].dtype == torch.uint8


def test_zoom_in_matches_opencv_resize_and_centre_crop():
    x = patches(1, 40, 40, seed=3)[0]
    y = zoom(x, 1.5)
    big = cv2.resize(x.permute(1, 2, 0).numpy(), (60, 60), interpolation=cv2.INTER_LINEAR)
    ref = big[10:50, 10:50].transpose(2, 0, 1).astype(int)
    assert y.shape == x.shape
    assert np.abs(y.numpy().astype(int) - ref).max() <= 1


def test_zoom_out_pads_by_reflection_not_black():
    x = torch.full((3, 64, 64), 120, dtype=torch.uint8)
    y = zoom(x, 0.7)
    assert y.shape == x.shape and torch.equal(y, x)
    ramp = torch.arange(64, dtype=torch.float32).expand(3, 64, 64).contiguous()
    z = zoom(ramp, 0.75)  # columns shrink towards the centre
    centre = z[0, 32].numpy()
    np.testing.assert_allclose(centre[24:40], (np.arange(24, 40) - 31.5) / 0.75 + 31.5, atol=0.6)


def test_random_zoom_draws_per_image():
    torch.manual_seed(0)
    ramp = torch.arange(64, dtype=torch.float32).expand(4, 3, 64, 64).contiguous()
    out = RandomZoom((0.7, 1.4))(ramp)
    slopes = (out[:, 0, 32, 40] - out[:, 0, 32, 24]) / 16
    assert out.shape == ramp.shape and len(set(np.round(slopes.numpy(), 4))) == 4


@pytest.mark.parametrize("layout", ["chw", "nchw"])
def test_mirror_probability_one_reverses_the_columns_only(layout):
    x = patches(3)
    x = x[0] if layout == "chw" else x
    y = off(mirror_p=1.0)(x)
    expected = torch.from_numpy(np.ascontiguousarray(x.numpy()[..., ::-1]))
    assert y.dtype == x.dtype and torch.equal(y, expected)


def test_random_mirror_draws_per_image_and_leaves_the_rest_unchanged():
    torch.manual_seed(0)
    x = patches(200, 8, 8)
    y = RandomMirror(0.5)(x)
    flipped = torch.tensor([torch.equal(a, b.flip(-1)) for a, b in zip(y, x)])
    kept = torch.tensor([torch.equal(a, b) for a, b in zip(y, x)])
    assert bool((flipped ^ kept).all())  # each image one or the other, never both
    assert 70 < int(flipped.sum()) < 130  # Binomial(200, 0.5): 99.99 % inside


PALETTE = torch.tensor([[200, 30, 30], [30, 200, 30], [30, 30, 200]], dtype=torch.uint8)


def _painted_classes(n: int, size: int = 64, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    """(n, 3, size, size) images painted in :data:`PALETTE` by a class map of 8 px blocks,
    and that map (n, size, size) int8."""
    g = torch.Generator().manual_seed(seed)
    blocks = torch.randint(0, 3, (n, size // 8, size // 8), generator=g)
    classes = blocks.repeat_interleave(8, 1).repeat_interleave(8, 2).to(torch.int8)
    return PALETTE[classes.long()].permute(0, 3, 1, 2).contiguous(), classes


def _decoded(images: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The palette class of each pixel, and where it is certain: every pixel of its 3 x 3
    neighbourhood within 2 levels of that colour (no bilinear mixing of two classes)."""
    d = (images.unsqueeze(1).int() - PALETTE.int()[None, :, :, None, None]).abs().amax(2)
    cls = d.argmin(1)
    exact = (d.amin(1) <= 2).float()
    clean = -torch.nn.functional.max_pool2d(-exact[:, None], 3, 1, 1)[:, 0] > 0.5
    return cls, clean


@pytest.mark.parametrize("batched", [False, True])
def test_a_class_mask_follows_the_zoom_and_mirror_of_its_image(batched):
    torch.manual_seed(1)
    images, classes = _painted_classes(12)
    t = off(scale=(0.6, 1.5), mirror_p=0.5)
    if batched:
        out, mask = t(images, tv_tensors.Mask(classes))
    else:
        pairs = [t(x, tv_tensors.Mask(m)) for x, m in zip(images, classes)]
        out = torch.stack([o for o, _ in pairs])
        mask = torch.stack([m for _, m in pairs])
    assert isinstance(mask, tv_tensors.Mask) or not batched
    assert mask.dtype == torch.int8 and mask.shape == classes.shape
    cls, clean = _decoded(out)
    assert clean.float().mean() > 0.5  # most pixels lie away from a block edge
    assert torch.equal(cls[clean], mask.as_subclass(torch.Tensor)[clean].long())
    assert not torch.equal(mask.as_subclass(torch.Tensor), classes)  # the maps did move


def test_the_photometric_transforms_leave_a_class_mask_unchanged():
    torch.manual_seed(2)
    images, classes = _painted_classes(4)
    t = photometric_augmentation(scale=None, mirror_p=0.0, shadow_p=1.0)
    for x, m in zip(images, classes):
        y, got = t(x, tv_tensors.Mask(m))
        assert not torch.equal(y, x) and torch.equal(got.as_subclass(torch.Tensor), m)


def test_nearest_zoom_of_a_class_map_reads_the_bilinear_zooms_pixel_grid():
    # a ramp of 64 integer labels, one per column: the nearest zoom picks, at each output
    # column, the input column nearest to where the bilinear zoom reads it
    ramp = torch.arange(64, dtype=torch.int64).expand(64, 64).contiguous()
    for factor in (0.75, 1.5):
        got = zoom(ramp, factor, nearest=True)
        linear = zoom(ramp.to(torch.float32).expand(3, 64, 64), factor)[0]
        assert got.dtype == torch.int64
        assert (got[32].float() - linear[32]).abs().max() <= 0.5 + 1e-4


def test_bad_arguments_name_themselves():
    with pytest.raises(ValueError, match="strength"):
        RandomCastShadow(strength=(0.5, 0.2))
    with pytest.raises(ValueError, match="scale"):
        RandomZoom((0.1, 1.0))
    with pytest.raises(ValueError, match="hue"):
        photometric_augmentation(hue=0.7)
    with pytest.raises(ValueError, match="brightness"):
        photometric_augmentation(brightness=-1)
    with pytest.raises(ValueError, match="RGB images"):
        RandomCastShadow(p=1.0)(torch.zeros(1, 4, 8, 8))
    with pytest.raises(ValueError, match="tint"):
        RandomCastShadow(tint=1.5)
    with pytest.raises(ValueError, match="stripe_width"):
        RandomCastShadow(stripe_width=(0.0, 0.5))
    with pytest.raises(ValueError, match="whole_p"):
        RandomCastShadow(whole_p=1.2)
    with pytest.raises(ValueError, match="flatten"):
        RandomCastShadow(flatten=(0.5, 0.2))
    with pytest.raises(ValueError, match="sigma_px"):
        RandomCastShadow(sigma_px=0.0)
    with pytest.raises(ValueError, match="log_gain"):
        RandomIlluminant(log_gain=-0.1)
    with pytest.raises(ValueError, match="RandomMirror: p"):
        RandomMirror(1.5)
    with pytest.raises(ValueError, match="RandomExposure: stops"):
        RandomExposure((1.0, -1.0))
    with pytest.raises(ValueError, match="exposure_stops"):
        photometric_augmentation(exposure_stops=(-5.0, 0.0))


def test_the_data_config_augmentation_is_the_function_default():
    import inspect
    from pathlib import Path

    from omegaconf import OmegaConf

    conf = Path(__file__).resolve().parents[1] / "conf" / "data" / "terrain_image.yaml"
    augment = OmegaConf.to_container(OmegaConf.load(conf).augment)
    augment.pop("_target_")
    defaults = {
        k: p.default for k, p in inspect.signature(photometric_augmentation).parameters.items()
    }
    assert set(augment) == set(defaults)
    for key, value in augment.items():
        expected = tuple(value) if isinstance(value, list) else value
        assert defaults[key] == expected, key


@pytest.mark.parametrize("margin", [0, 8])
def test_border_paste_replaces_one_side_strip_by_another_patchs_and_never_the_centre(margin):
    # patch i is the constant i: what lands in it, and where, is read off its values
    n, h, w, max_frac, m = 40, 64 + 2 * margin, 48 + 2 * margin, 0.4, margin
    batch = torch.arange(n, dtype=torch.uint8).view(n, 1, 1, 1).expand(n, 3, h, w).clone()
    torch.manual_seed(0)
    out = paste_borders(batch, p=1.0, max_frac=max_frac, margin_px=m)
    assert torch.equal(batch, torch.arange(n, dtype=torch.uint8).view(n, 1, 1, 1).expand_as(batch))
    widths = []
    for i in range(n):
        own = out[i, 0] == i
        foreign = ~own
        donors = out[i, 0][foreign].unique()
        assert donors.numel() == 1 and int(donors) != i  # one other patch
        assert torch.equal(out[i], out[i, :1].expand(3, h, w))  # all channels alike
        rows, cols = foreign.any(1).nonzero().flatten(), foreign.any(0).nonzero().flatten()
        # the foreign pixels are a full-width band of rows at the top or bottom, or a
        # full-height band of columns at the left or right
        if foreign.all(1)[rows].all() and len(rows) < h:
            assert rows[0] == 0 or rows[-1] == h - 1
            assert torch.equal(rows, torch.arange(int(rows[0]), int(rows[-1]) + 1))
            widths.append((len(rows) - m) / (h - 2 * m))  # into the patch past its margin
        else:
            assert foreign.all(0)[cols].all()
            assert cols[0] == 0 or cols[-1] == w - 1
            widths.append((len(cols) - m) / (w - 2 * m))
        assert own[(h - 1) // 2 : h // 2 + 1, (w - 1) // 2 : w // 2 + 1].all()  # the centre
    assert min(widths) > 0 and max(widths) <= max_frac


def test_border_paste_probability_zero_or_one_patch_is_the_identity_and_bad_values_name_the_key():
    batch = patches(n=5)
    assert torch.equal(paste_borders(batch, p=0.0), batch)
    assert torch.equal(paste_borders(batch[:1], p=1.0), batch[:1])
    torch.manual_seed(2)
    big = patches(n=400, h=16, w=16)
    changed = (paste_borders(big, p=0.3) != big).flatten(1).any(1).float().mean()
    # the strip comes from another random patch: it differs from the own pixels almost surely
    assert abs(float(changed) - 0.3) < 0.07  # binomial: 3 standard deviations of 400 draws
    with pytest.raises(ValueError, match="data.border_paste_p"):
        paste_borders(batch, p=1.5)
    with pytest.raises(ValueError, match="data.border_paste_max"):
        paste_borders(batch, p=0.5, max_frac=0.5)
    with pytest.raises(ValueError, match="margin_px=8 must leave pixels of 16 x 16"):
        paste_borders(patches(n=2, h=16, w=16), p=0.5, margin_px=8)
