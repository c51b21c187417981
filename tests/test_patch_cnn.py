"""The fully convolutional terrain patch CNN: shapes, stride, receptive field, training, export."""

import math

import cv2
import numpy as np
import pytest
import torch

from trav_nets.export import quiet_jit, script_quietly
from trav_nets.nets import NETS, PatchCNN, normalise_rgb
from trav_nets.nets.patch_cnn import (
    CHROMA_EPS,
    RECEPTIVE_FIELD_PX,
    RGB_MEAN,
    RGB_STD,
    STRIDE,
    crop_margin,
    gaussian_kernel,
    margin_cells,
)


def trained_bn_net(
    k: int = 4, seed: int = 0, chroma: bool = False, class_pool: str = "mean", window: int = 0
) -> PatchCNN:
    """An eval-mode net whose batch-norm statistics are not the identity."""
    torch.manual_seed(seed)
    net = PatchCNN(k, width=16, chroma=chroma, class_pool=class_pool, class_window=window)
    net.train()
    with torch.no_grad():
        net(torch.randn(8, 3, 64, 64) * 2 + 0.5)
    return net.eval()


def test_registered_as_patch_cnn():
    assert NETS["patch_cnn"] is PatchCNN
    assert PatchCNN.family == "terrain_image"


@pytest.mark.parametrize("hw", [(64, 64), (240, 320), (97, 131), (65, 72), (8, 17)])
def test_dense_maps_have_ceil_of_input_over_stride_cells(hw):
    h, w = hw
    net = PatchCNN(5, width=8).eval()
    with torch.no_grad():
        logits, cost = net(torch.randn(2, 3, h, w))
    cells = (int(np.ceil(h / 8)), int(np.ceil(w / 8)))
    assert STRIDE == 8
    assert logits.shape == (2, 5, *cells)
    assert cost.shape == (2, 1, *cells)
    assert net.output_size(h, w) == cells


def _positive_net() -> PatchCNN:
    """Positive weights, identity batch norm: every ReLU is active on positive inputs, so an
    output's gradient is non-zero over exactly its receptive field."""
    net = PatchCNN(2, width=8).eval()
    with torch.no_grad():
        for p in net.parameters():
            p.fill_(0.05)
    return net


def test_cell_is_centred_on_pixel_8u_and_sees_71_px():
    net = _positive_net()
    x = torch.rand(1, 3, 160, 176, requires_grad=True)
    u, v = 9, 11
    logits, _ = net(x)
    logits[0, 0, u, v].backward()
    rows = np.flatnonzero(x.grad[0].abs().sum((0, 2)).numpy())
    cols = np.flatnonzero(x.grad[0].abs().sum((0, 1)).numpy())
    half = (RECEPTIVE_FIELD_PX - 1) // 2
    assert (rows[0], rows[-1]) == (8 * u - half, 8 * u + half)
    assert (cols[0], cols[-1]) == (8 * v - half, 8 * v + half)
    assert RECEPTIVE_FIELD_PX == 71 >= 64


def test_patch_outputs_are_the_spatial_mean_of_the_dense_maps():
    net = trained_bn_net()
    x = torch.randn(3, 3, 64, 64)
    with torch.no_grad():
        logits, cost = net(x)
        patch_logits, patch_cost = net.patch_outputs(x)
    assert patch_logits.shape == (3, 4) and patch_cost.shape == (3,)
    ref_logits = logits.numpy().reshape(3, 4, -1).mean(-1)
    ref_cost = cost.numpy().reshape(3, -1).mean(-1)
    np.testing.assert_allclose(patch_logits.numpy(), ref_logits, atol=1e-6)
    np.testing.assert_allclose(patch_cost.numpy(), ref_cost, atol=1e-6)


# (patch side, ((cell, weight), ...)): the centre pixel (S - 1) / 2 in cells of 8 px, by hand
CENTRE_CELLS = {
    64: ((3, 0.0625), (4, 0.9375)),  # pixel 31.5 = cell 3.9375
    72: ((4, 0.5625), (5, 0.4375)),  # pixel 35.5 = cell 4.4375
    65: ((4, 1.0),),  # pixel 32 = cell 4 exactly
}


@pytest.mark.parametrize("side", sorted(CENTRE_CELLS))
def test_centre_pool_reads_the_class_map_at_the_patch_centre_pixel(side):
    net = trained_bn_net(class_pool="centre")
    x = torch.randn(3, 3, side, side)
    with torch.no_grad():
        logits, cost = net(x)
        patch_logits, patch_cost = net.patch_outputs(x)
    maps = logits.numpy()
    ref = sum(
        wy * wx * maps[:, :, cy, cx]
        for cy, wy in CENTRE_CELLS[side]
        for cx, wx in CENTRE_CELLS[side]
    )
    np.testing.assert_allclose(patch_logits.numpy(), ref, atol=1e-5)
    # the cost is still the mean over the patch
    np.testing.assert_allclose(patch_cost.numpy(), cost.numpy().reshape(3, -1).mean(-1), atol=1e-6)


def test_prob_mean_pool_gives_the_mean_of_the_cells_probabilities():
    net = trained_bn_net(class_pool="prob_mean")
    x = torch.randn(3, 3, 64, 64)
    with torch.no_grad():
        logits, cost = net(x)
        patch_logits, patch_cost = net.patch_outputs(x)
    z = logits.numpy().astype(np.float64).reshape(3, 4, -1)
    p = np.exp(z - z.max(axis=1, keepdims=True))
    p /= p.sum(axis=1, keepdims=True)  # softmax of each cell
    ref = p.mean(axis=-1)
    np.testing.assert_allclose(torch.softmax(patch_logits, 1).numpy(), ref, atol=1e-6)
    np.testing.assert_allclose(patch_logits.exp().numpy(), ref, atol=1e-6)  # log-probabilities
    np.testing.assert_allclose(patch_cost.numpy(), cost.numpy().reshape(3, -1).mean(-1), atol=1e-6)


def test_one_confident_cell_outvotes_the_rest_in_the_logit_mean_only():
    """63 cells mildly for class 0, one cell very sure of class 1: the mean of logits picks
    class 1, the mean of probabilities class 0 (hand-computed)."""
    maps = torch.zeros(1, 2, 8, 8)
    maps[0, 0] = 1.0  # each cell: p(class 0) = sigmoid(1) = 0.73
    maps[0, :, 0, 0] = torch.tensor([0.0, 200.0])
    net = PatchCNN(2, width=8, class_pool="prob_mean")
    net.forward = lambda x: (maps, torch.zeros(1, 1, 8, 8))
    p = torch.softmax(net.patch_outputs(torch.zeros(1, 3, 64, 64))[0], 1)
    assert float(p[0, 0]) == pytest.approx(63 / 64 * (1 / (1 + math.exp(-1))), rel=1e-6)
    net.class_pool = "mean"
    # mean logits: class 0 63/64, class 1 200/64
    assert int(net.patch_outputs(torch.zeros(1, 3, 64, 64))[0].argmax()) == 1


def test_centre_pool_ignores_the_patch_border_that_the_mean_pool_reads():
    """Changing only pixels outside the centre cells' receptive fields moves the
    mean-pooled logits, not the centre ones. A 96 px patch's centre, pixel 47.5, lies
    between cells 5 and 6 (pixels 40 and 48), which see 35 px either side: up to 83."""
    mean_net = trained_bn_net(class_pool="mean")
    centre_net = trained_bn_net(class_pool="centre")
    x = torch.randn(2, 3, 96, 96)
    y = x.clone()
    y[..., :, 84:] = 5.0  # columns 84..95
    with torch.no_grad():
        assert not torch.allclose(mean_net.patch_outputs(x)[0], mean_net.patch_outputs(y)[0])
        a, b = centre_net.patch_outputs(x)[0], centre_net.patch_outputs(y)[0]
    torch.testing.assert_close(a, b, atol=1e-6, rtol=0)


def test_normalise_rgb_matches_numpy():
    rgb = torch.randint(0, 256, (2, 3, 5, 7), dtype=torch.uint8)
    ref = (rgb.numpy() / 255.0 - np.array(RGB_MEAN)[:, None, None]) / np.array(RGB_STD)[
        :, None, None
    ]
    np.testing.assert_allclose(normalise_rgb(rgb).numpy(), ref, atol=1e-5)
    np.testing.assert_allclose(normalise_rgb(rgb.float() / 255).numpy(), ref, atol=1e-5)
    assert normalise_rgb(rgb[0]).shape == (3, 5, 7)
    with pytest.raises(ValueError, match="rgb must be"):
        normalise_rgb(torch.zeros(1, 4, 5, 5))


def test_log_chromaticity_matches_numpy_ratios_of_the_uint8_image():
    rgb = torch.randint(0, 256, (2, 3, 9, 11), dtype=torch.uint8)
    net = PatchCNN(3, width=8, chroma=True)
    got = net.log_chromaticity(normalise_rgb(rgb)).numpy()
    r, g, b = (rgb.numpy().astype(np.float64) / 255.0).transpose(1, 0, 2, 3)
    e = CHROMA_EPS
    ref = np.stack([np.log((r + e) / (g + e)), np.log((b + e) / (g + e))], axis=1)
    np.testing.assert_allclose(got, ref, atol=2e-5)


def _sunlit_texture() -> torch.Tensor:
    """(1, 3, 16, 16) RGB in [0.4, 1]: well above CHROMA_EPS, so a halving shadow stays above it."""
    torch.manual_seed(0)
    return 0.4 + 0.6 * torch.rand(1, 3, 16, 16)


def test_log_chromaticity_ignores_a_shadow_and_offsets_an_illuminant():
    rgb = _sunlit_texture()
    net = PatchCNN(3, width=8, chroma=True)
    chroma = net.log_chromaticity(normalise_rgb(rgb))
    shade = net.log_chromaticity(normalise_rgb(rgb * 0.5))
    # the shadow moves log((r + e) / (g + e)) by at most log of the eps-ratio change
    bound = np.log((1 + CHROMA_EPS / 0.2) / (1 + CHROMA_EPS / 0.4)) * 2
    assert float((shade - chroma).abs().max()) < bound < 0.1
    gains = torch.tensor([1.1, 1.0, 0.9]).reshape(1, 3, 1, 1)
    tinted = net.log_chromaticity(normalise_rgb(rgb * gains))
    offset = (tinted - chroma).mean(dim=(2, 3)).flatten()
    np.testing.assert_allclose(offset.numpy(), np.log([1.1, 0.9]), atol=0.01)


def test_log_input_is_the_log_of_the_uint8_image_centred_on_the_mean_colour():
    rgb = torch.randint(0, 256, (2, 3, 9, 11), dtype=torch.uint8)
    net = PatchCNN(3, width=8, log_input=True)
    got = net.log_rgb(normalise_rgb(rgb)).numpy()
    e = CHROMA_EPS
    mean = np.array(RGB_MEAN)[None, :, None, None]
    ref = np.log(rgb.numpy().astype(np.float64) / 255.0 + e) - np.log(mean + e)
    np.testing.assert_allclose(got, ref, atol=2e-5)
    # the mean colour is zero, so zero padding stays the mean colour
    grey = torch.tensor(RGB_MEAN).reshape(1, 3, 1, 1).expand(1, 3, 4, 4)
    assert float(net.log_rgb(normalise_rgb(grey)).abs().max()) < 1e-6


def test_log_input_turns_a_shadow_into_one_shift_and_keeps_the_contrast_of_shaded_texture():
    rgb = _sunlit_texture()
    net = PatchCNN(3, width=8, log_input=True)
    sun = net.log_rgb(normalise_rgb(rgb))
    shade = net.log_rgb(normalise_rgb(rgb * 0.5))
    shift = shade - sun
    # log(0.5 r + e) - log(r + e) lies between log(0.5) and log((0.2 + e) / (0.4 + e))
    lo, hi = np.log(0.5), np.log((0.2 + CHROMA_EPS) / (0.4 + CHROMA_EPS))
    assert lo - 1e-6 < float(shift.min()) <= float(shift.max()) < hi + 1e-6

    # a horizontal difference (a zero-sum filter) of shaded texture keeps most of its
    # contrast, where on linear RGB it halves
    def dx(t: torch.Tensor) -> torch.Tensor:
        return (t[..., 1:] - t[..., :-1]).abs().mean()

    assert float(dx(shade) / dx(sun)) > 0.9
    lin = normalise_rgb(rgb * 0.5), normalise_rgb(rgb)
    np.testing.assert_allclose(float(dx(lin[0]) / dx(lin[1])), 0.5, rtol=1e-4)


def test_a_log_input_net_keeps_three_channels_and_its_output_changes_with_the_option():
    torch.manual_seed(0)
    plain = PatchCNN(3, width=8).eval()
    logged = PatchCNN(3, width=8, log_input=True).eval()
    logged.load_state_dict(plain.state_dict())
    assert logged.trunk[0][0].in_channels == 3
    both = PatchCNN(3, width=8, log_input=True, chroma=True)
    assert both.trunk[0][0].in_channels == 5
    x = normalise_rgb(torch.randint(0, 256, (1, 3, 32, 32), dtype=torch.uint8))
    with torch.no_grad():
        got, _ = logged(x)
        ref, _ = plain(logged.log_rgb(x))
    torch.testing.assert_close(got, ref)


@pytest.mark.parametrize("sigma", [0.8, 3.0, 16.0])
def test_gaussian_kernel_is_opencvs_sampled_gaussian(sigma):
    k = gaussian_kernel(sigma)
    r = math.ceil(3 * sigma)
    ref = cv2.getGaussianKernel(2 * r + 1, sigma, cv2.CV_64F).ravel()
    np.testing.assert_allclose(k.numpy(), ref, atol=1e-7)
    assert gaussian_kernel(0.0).tolist() == [1.0]


def test_input_without_brightness_is_log_rgb_less_the_normalised_local_mean_of_log_intensity():
    rgb = torch.randint(0, 256, (2, 3, 30, 41), dtype=torch.uint8)
    sigma = 4.0
    net = PatchCNN(3, width=8, local_norm_px=sigma)
    got = net.without_brightness(normalise_rgb(rgb)).numpy()
    e = CHROMA_EPS
    log_rgb = np.log(rgb.numpy().astype(np.float64) / 255.0 + e)
    log_rgb -= np.log(np.array(RGB_MEAN) + e)[None, :, None, None]
    r = math.ceil(3 * sigma)

    def blur(img):  # zero outside, like the net's padded convolution
        return cv2.GaussianBlur(
            img, (2 * r + 1, 2 * r + 1), sigma, sigmaY=sigma, borderType=cv2.BORDER_CONSTANT
        )

    ones = blur(np.ones(rgb.shape[-2:]))
    for i in range(rgb.shape[0]):
        level = blur(log_rgb[i].mean(axis=0)) / ones
        np.testing.assert_allclose(got[i], log_rgb[i] - level[None], atol=2e-5)


def test_a_net_without_brightness_reads_shaded_ground_as_sunlit_and_widens_its_field():
    torch.manual_seed(0)
    net = PatchCNN(3, width=8, local_norm_px=6.0).eval()
    plain = PatchCNN(3, width=8, log_input=True).eval()
    plain.load_state_dict(net.state_dict())
    # mid-grey texture, far from black (CHROMA_EPS) and from saturation
    rgb = (0.25 + 0.3 * torch.rand(1, 3, 64, 64)).clamp(0, 1)
    with torch.no_grad():
        sun, _ = net(normalise_rgb(rgb))
        shade, _ = net(normalise_rgb(rgb * 0.4))
        plain_sun, _ = plain(normalise_rgb(rgb))
        plain_shade, _ = plain(normalise_rgb(rgb * 0.4))
    # a uniform factor of light is one shift of the log intensity, which the local mean
    # takes away (exactly but for e); the log input keeps it
    assert float((shade - sun).abs().max()) < 0.02 * float(sun.abs().max())
    assert float((plain_shade - plain_sun).abs().max()) > 10 * float((shade - sun).abs().max())
    assert net.receptive_field_px == RECEPTIVE_FIELD_PX + 2 * math.ceil(3 * 6.0)
    with pytest.raises(ValueError, match="local_norm_px"):
        PatchCNN(3, local_norm_px=-1.0)


def test_chroma_net_reads_five_channels_and_keeps_stride_and_field():
    net = PatchCNN(3, width=8, chroma=True).eval()
    assert net.trunk[0][0].in_channels == 5
    with torch.no_grad():
        for p in net.parameters():
            p.fill_(0.05)
    x = torch.rand(1, 3, 160, 176, requires_grad=True)
    logits, cost = net(x)
    assert logits.shape == (1, 3, 20, 22) and cost.shape == (1, 1, 20, 22)
    logits[0, 0, 9, 11].backward()
    rows = np.flatnonzero(x.grad[0].abs().sum((0, 2)).numpy())
    half = (RECEPTIVE_FIELD_PX - 1) // 2
    assert (rows[0], rows[-1]) == (72 - half, 72 + half)


def test_constructor_rejects_bad_sizes():
    with pytest.raises(ValueError, match="num_classes"):
        PatchCNN(1)
    with pytest.raises(ValueError, match="width"):
        PatchCNN(3, width=7)
    with pytest.raises(ValueError, match="input_std"):
        PatchCNN(3, chroma=True, input_std=(0.2, 0.0, 0.2))
    with pytest.raises(ValueError, match="class_pool.*'center'"):
        PatchCNN(3, class_pool="center")
    with pytest.raises(ValueError, match="class_window must be an int >= 0"):
        PatchCNN(3, class_window=-1)
    with pytest.raises(ValueError, match="class_window must be an int >= 0"):
        PatchCNN(3, class_window=2.5)
    with pytest.raises(ValueError, match="class_window=8 .* class_pool must be 'mean'"):
        PatchCNN(3, class_window=8, class_pool="centre")


def test_overfits_one_small_batch():
    torch.manual_seed(0)
    net = PatchCNN(3, width=16, dropout=0.0)
    x = torch.randn(12, 3, 64, 64)
    y = torch.arange(12) % 3
    c = torch.randn(12)
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)

    def loss_of() -> torch.Tensor:
        logits, cost = net.patch_outputs(x)
        ce = torch.nn.functional.cross_entropy(logits, y)
        return ce + torch.nn.functional.mse_loss(cost, c)

    net.eval()
    with torch.no_grad():
        before = float(loss_of())
    net.train()
    for _ in range(60):
        opt.zero_grad()
        loss_of().backward()
        opt.step()
    net.eval()
    with torch.no_grad():
        after = float(loss_of())
        logits, _ = net.patch_outputs(x)
    assert after < before / 10, (before, after)
    assert (logits.argmax(1) == y).all()


@pytest.mark.parametrize("chroma, window", [(False, 0), (True, 0), (False, 8)])
def test_torchscript_and_export_match_eager_at_several_sizes(chroma, window):
    net = trained_bn_net(chroma=chroma, window=window)
    scripted = script_quietly(net)
    h = torch.export.Dim("h", min=64, max=4096)
    w = torch.export.Dim("w", min=64, max=4096)
    n = torch.export.Dim("n", min=1, max=1024)
    with torch.no_grad():
        ep = torch.export.export(
            net, (torch.randn(2, 3, 96, 128),), dynamic_shapes=({0: n, 2: h, 3: w},)
        )
    exported = ep.module()
    for shape in [(1, 3, 64, 64), (3, 3, 97, 131), (2, 3, 240, 320)]:
        x = torch.randn(shape)
        with torch.no_grad(), quiet_jit():
            ref = net(x)
            for got in (scripted(x), exported(x)):
                for a, b in zip(got, ref):
                    assert a.shape == b.shape
                    assert (a - b).abs().max() <= 1e-5


# (input side, margin): the cells whose centres 8 u lie in [m, side - m), by hand
MARGIN_CELLS = {(64, 0): (0, 8), (96, 16): (2, 10), (100, 10): (2, 12), (80, 8): (1, 9)}


@pytest.mark.parametrize(("side", "margin"), sorted(MARGIN_CELLS))
def test_margin_cells_are_those_centred_inside_the_patch(side, margin):
    cells = margin_cells(side, margin)
    assert (cells.start, cells.stop) == MARGIN_CELLS[side, margin]


def test_margin_cells_name_a_margin_that_leaves_no_cell():
    with pytest.raises(ValueError, match="margin_px=9 must leave a cell centred inside 20 px"):
        margin_cells(20, 9)  # pixels 9-10 of 20: no cell centre 8 u among them
    with pytest.raises(ValueError, match="margin_px=-1"):
        margin_cells(64, -1)


def test_patch_outputs_with_a_margin_pool_only_the_patch_cells():
    net = trained_bn_net()
    x = torch.randn(3, 3, 96, 96)
    with torch.no_grad():
        logits, cost = net(x)
        patch_logits, patch_cost = net.patch_outputs(x, margin_px=16)
    inner = (slice(None), slice(None), slice(2, 10), slice(2, 10))  # MARGIN_CELLS[96, 16]
    np.testing.assert_allclose(
        patch_logits.numpy(), logits[inner].numpy().reshape(3, 4, -1).mean(-1), atol=1e-6
    )
    np.testing.assert_allclose(
        patch_cost.numpy(), cost[inner].numpy().reshape(3, -1).mean(-1), atol=1e-6
    )
    # the centre pool reads the centre of the whole input, the patch's (cells 5 and 6 of
    # 12, pixel 47.5: weights 0.0625 and 0.9375, by hand), and the cost over its cells
    centre = trained_bn_net(class_pool="centre")
    with torch.no_grad():
        logits, cost = centre(x)
        got_logits, got_cost = centre.patch_outputs(x, margin_px=16)
    w = {5: 0.0625, 6: 0.9375}
    ref = sum(w[i] * w[j] * logits[:, :, i, j] for i in w for j in w)
    np.testing.assert_allclose(got_logits.numpy(), ref.numpy(), atol=1e-5)
    np.testing.assert_allclose(
        got_cost.numpy(), cost[inner].numpy().reshape(3, -1).mean(-1), atol=1e-6
    )


def test_crop_margin_returns_the_inside_and_names_a_margin_too_wide():
    x = torch.arange(2 * 3 * 10 * 12).reshape(2, 3, 10, 12)
    assert torch.equal(crop_margin(x, 2), x[:, :, 2:8, 2:10])
    assert crop_margin(x, 0) is x
    with pytest.raises(ValueError, match="margin_px=5"):
        crop_margin(x, 5)
    with pytest.raises(ValueError, match="margin_px=-1"):
        crop_margin(x, -1)


def _window_reference(net: PatchCNN, x: torch.Tensor) -> np.ndarray:
    """The window head's class map by hand: for each cell (u, v), the mean of the trunk's
    features over the cells u - 4 .. u + 3, v - 4 .. v + 3 that exist, then the MLP
    (1x1 convolution, ReLU, 1x1 convolution) written out in numpy."""
    with torch.no_grad():
        h = net.features(x).numpy()  # (N, C, H', W')
    w1 = net.class_hidden[0].weight.detach().numpy()[:, :, 0, 0]
    b1 = net.class_hidden[0].bias.detach().numpy()
    w2 = net.class_head.weight.detach().numpy()[:, :, 0, 0]
    b2 = net.class_head.bias.detach().numpy()
    n, _, rows, cols = h.shape
    out = np.zeros((n, w2.shape[0], rows, cols))
    for u in range(rows):
        for v in range(cols):
            window = h[:, :, max(u - 4, 0) : u + 4, max(v - 4, 0) : v + 4]
            mean = window.reshape(n, h.shape[1], -1).mean(-1)
            out[:, :, u, v] = np.maximum(mean @ w1.T + b1, 0.0) @ w2.T + b2
    return out


def test_window_head_maps_each_cell_to_the_mlp_of_its_8_by_8_cell_window():
    net = trained_bn_net(window=8)
    x = torch.randn(2, 3, 97, 131)  # 13 x 17 cells: windows cut by every edge
    with torch.no_grad():
        logits, cost = net(x)
        plain = PatchCNN(4, width=16)
        plain.load_state_dict(net.state_dict(), strict=False)  # the same trunk and cost head
        plain.eval()
        _, plain_cost = plain(x)
    np.testing.assert_allclose(logits.numpy(), _window_reference(net, x), atol=1e-5)
    torch.testing.assert_close(cost, plain_cost)  # the cost head is the 1x1 one


@pytest.mark.parametrize("side, margin, centre", [(64, 0, 4), (96, 16, 6)])
def test_window_head_patch_logits_are_the_dense_map_at_the_patch_centre_cell(side, margin, centre):
    # the patch's cells are 8 u in [m, side - m): cells 0..7 and 2..9, whose window is
    # the one of cell 4 and of cell 6 (u - 4 .. u + 3)
    net = trained_bn_net(window=8)
    x = torch.randn(3, 3, side, side)
    with torch.no_grad():
        logits, cost = net(x)
        patch_logits, patch_cost = net.patch_outputs(x, margin)
    torch.testing.assert_close(patch_logits, logits[:, :, centre, centre], atol=1e-5, rtol=0)
    cells = slice(centre - 4, centre + 4)
    torch.testing.assert_close(patch_cost, cost[:, 0, cells, cells].mean((1, 2)))


def test_window_head_widens_the_class_field_by_seven_cells_and_not_the_cost_field():
    net = PatchCNN(2, width=8, class_window=8).eval()
    with torch.no_grad():
        for p in net.parameters():
            p.fill_(0.05)
    assert net.receptive_field_px == 71 + 8 * 7 == 127
    for head, half_lo, half_hi in ((0, 35 + 32, 35 + 24), (1, 35, 35)):
        x = torch.rand(1, 3, 200, 200, requires_grad=True)
        net(x)[head][0, 0, 12, 12].backward()
        rows = np.flatnonzero(x.grad[0].abs().sum((0, 2)).numpy())
        # the window covers cells 8..15: pixels 64 - 35 .. 120 + 35 for the class
        assert (rows[0], rows[-1]) == (96 - half_lo, 96 + half_hi)
