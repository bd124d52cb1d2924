"""Cases random scenes rarely hit, checked on both rasterisers: empty input, culling, the image
border, extreme shapes, and the skip/stop/clamp rules against hand-computed values."""

import math

import numpy as np
import pytest
import torch

from giga.renderer.rasterize_cpu import rasterize_cpu
from giga.renderer.rasterize_torch import rasterize_torch

RASTERIZERS = {"cpu": rasterize_cpu, "torch": rasterize_torch}
W, H = 32, 24
K = np.array([[50.0, 0, 16], [0, 50.0, 12], [0, 0, 1]])
BG = (0.1, 0.2, 0.3)


def gaussians(means, scales, opacities, colors=None, quats=None, dtype=torch.float64):
    n = len(means)
    quats = [[1.0, 0, 0, 0]] * n if quats is None else quats
    colors = [[0.9, 0.5, 0.1]] * n if colors is None else colors
    shapes = ((n, 3), (n, 4), (n, 3), (n,), (n, 3))
    arrays = (means, quats, scales, opacities, colors)
    return [torch.tensor(np.asarray(a, dtype=np.float64).reshape(shape), dtype=dtype)
            for a, shape in zip(arrays, shapes, strict=True)]


def render(name, tensors, pose=None, width=W, height=H, background=BG):
    leaves = [t.clone().requires_grad_(True) for t in tensors]
    color, depth, alpha = RASTERIZERS[name](*leaves, np.eye(4) if pose is None else pose, K, width, height,
                                            background)
    (color.sum() + depth.sum() + alpha.sum()).backward()
    return color.detach(), depth.detach(), alpha.detach(), [leaf.grad for leaf in leaves]


@pytest.mark.parametrize("name", RASTERIZERS)
@pytest.mark.parametrize("case", ["empty", "behind"])
def test_nothing_visible_gives_the_background(name, case):
    if case == "empty":
        tensors = gaussians(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros((0, 3)), np.zeros((0, 4)))
    else:
        tensors = gaussians([[0, 0, -3.0], [0.5, 0, 0.005]], [[0.3] * 3] * 2, [0.9, 0.9])
    color, depth, alpha, grads = render(name, tensors)
    assert torch.equal(color, torch.tensor(BG, dtype=torch.float64).expand(H, W, 3))
    assert float(depth.abs().max()) == 0 and float(alpha.abs().max()) == 0
    assert all(g is not None and float(g.abs().sum()) == 0 for g in grads)


@pytest.mark.parametrize("name", RASTERIZERS)
def test_single_gaussian_matches_the_closed_form(name):
    # Isotropic, on the axis: cov2d = (fx s / z)^2 + 0.3 per axis, so alpha = o exp(-d^2 / (2 cov)).
    color, depth, alpha, _ = render(name, gaussians([[0, 0, 5.0]], [[0.2] * 3], [0.5]))
    var = (50 * 0.2 / 5) ** 2 + 0.3
    for d in (0, 1, 3, 5):
        expect = 0.5 * math.exp(-0.5 * d * d / var)
        assert alpha[12, 16 + d].item() == pytest.approx(expect, rel=1e-12)
        assert alpha[12 + d, 16].item() == pytest.approx(expect, rel=1e-12)
        assert depth[12, 16 + d].item() == pytest.approx(5 * expect, rel=1e-12)
        assert color[12, 16 + d, 0].item() == pytest.approx(0.9 * expect + 0.1 * (1 - expect), rel=1e-12)


@pytest.mark.parametrize("name", RASTERIZERS)
def test_skip_stop_and_clamp_rules(name):
    # Opacity below 1/255 never shows.
    _, _, alpha, _ = render(name, gaussians([[0, 0, 5.0]], [[0.2] * 3], [0.0038]))
    assert float(alpha.max()) == 0
    # Opacity 1 is clamped to 0.99 at the centre.
    _, _, alpha, _ = render(name, gaussians([[0, 0, 5.0]], [[0.2] * 3], [1.0]))
    assert alpha[12, 16].item() == pytest.approx(0.99, rel=1e-12)
    # A stack of 0.95: T = 0.05, 0.0025, 1.25e-4, then 6.25e-6 < 1e-4, so the fourth is left out.
    colors = [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0]]
    tensors = gaussians([[0, 0, z] for z in (2.0, 3.0, 4.0, 5.0, 6.0)], [[0.2] * 3] * 5, [0.95] * 5, colors)
    color, depth, alpha, grads = render(name, tensors)
    weights = [0.95, 0.95 * 0.05, 0.95 * 0.0025]
    assert alpha[12, 16].item() == pytest.approx(1 - 1.25e-4, rel=1e-12)
    assert depth[12, 16].item() == pytest.approx(sum(w * z for w, z in zip(weights, (2, 3, 4), strict=True)), rel=1e-12)
    expect = [w + 1.25e-4 * b for w, b in zip(weights, BG, strict=True)]
    assert color[12, 16].tolist() == pytest.approx(expect, rel=1e-12)


def _parity(tensors, pose=None, width=W, height=H):
    ref = render("torch", tensors, pose, width, height)
    got = render("cpu", [t.float() for t in tensors], pose, width, height)
    for a, b in zip((*got[:3], *got[3]), (*ref[:3], *ref[3]), strict=True):
        # float32 sums: a gradient that is zero by symmetry (a round Gaussian's rotation) comes out
        # within rounding of zero, in an order that depends on the SIMD width
        assert float((a.double() - b).norm()) <= 1e-4 * float(b.norm()) + 1e-5
    return ref


def test_gaussian_straddling_the_border():
    # Centred 2 px left of the image: half of it shows, and the parts of tiles it covers agree.
    ref = _parity(gaussians([[-18 * 5 / 50, 0.1, 5.0], [0.9, -0.5, 4.0]], [[0.3] * 3, [0.15] * 3], [0.8, 0.6]))
    alpha = ref[2]
    assert float(alpha[:, 0].max()) > 0.3 and float(alpha[:, W // 2].max()) < 0.01


def test_very_anisotropic_and_tiny_gaussians():
    rng = np.random.default_rng(5)
    n = 40
    quats = rng.normal(size=(n, 4))
    scales = np.where(rng.random((n, 3)) < 0.5, 3.0, 0.003) * rng.uniform(0.5, 1.5, (n, 3))
    scales[:5] = 0.001  # far below a pixel: the eps2d low-pass keeps them visible
    means = np.c_[rng.uniform(-1.5, 1.5, n), rng.uniform(-1, 1, n), rng.uniform(3, 9, n)]
    _parity(gaussians(means, scales, rng.uniform(0.1, 1.0, n), rng.random((n, 3)),
                      quats / np.linalg.norm(quats, axis=1, keepdims=True)))


def test_huge_gaussian_near_the_camera_over_every_tile():
    _parity(gaussians([[0.2, 0.1, 0.5], [0, 0, 3.0]], [[2.0, 1.0, 0.5], [0.3] * 3], [0.7, 0.9]),
            width=67, height=41)


def test_gaussians_centred_outside_the_widened_view():
    # x/z and y/z beyond the view widened by 30 %: the Jacobian is clamped there (and passes no
    # gradient through the clamp), yet these large Gaussians still reach into the image.
    ref = _parity(gaussians([[1.2, 0.0, 2.0], [-0.2, -1.0, 2.0], [-1.5, 1.1, 2.5]], [[1.0, 0.6, 0.8]] * 3,
                            [0.9, 0.8, 0.7], [[0.9, 0.1, 0.1], [0.1, 0.9, 0.1], [0.1, 0.1, 0.9]]))
    assert float(ref[2].min()) > 0.05


@pytest.mark.parametrize("name", RASTERIZERS)
def test_bad_inputs_name_the_argument(name):
    good = gaussians([[0, 0, 5.0]], [[0.2] * 3], [0.5])
    rasterize = RASTERIZERS[name]
    with pytest.raises(ValueError, match="opacities"):
        rasterize(good[0], good[1], good[2], good[3][:, None], good[4], np.eye(4), K, W, H)
    with pytest.raises(ValueError, match="colors"):
        rasterize(*good[:4], good[4].float(), np.eye(4), K, W, H)
    with pytest.raises(TypeError, match="scales"):
        rasterize(good[0], good[1], [0.2, 0.2, 0.2], *good[3:], np.eye(4), K, W, H)
    with pytest.raises(ValueError, match="world_T_cam"):
        rasterize(*good, np.eye(3), K, W, H)
    with pytest.raises(ValueError, match="K"):
        rasterize(*good, np.eye(4), -K, W, H)
    with pytest.raises(ValueError, match="background"):
        rasterize(*good, np.eye(4), K, W, H, (0.0, 0.0))
