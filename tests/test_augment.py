import numpy as np
import pytest
import torch

from wmhri.augment import AugmentConfig, augment
from wmhri.training import FitConfig
from wmhri.vision import VAE, VAEConfig, probe_confusions, probe_predictions, train_vae


def _images(n=6, side=32, seed=0) -> torch.Tensor:
    return torch.rand(n, 3, side, side, generator=torch.Generator().manual_seed(seed))


def test_augment_keeps_shape_dtype_range_and_is_seeded():
    x = _images()
    a = augment(x, torch.Generator().manual_seed(1))
    b = augment(x, torch.Generator().manual_seed(1))
    c = augment(x, torch.Generator().manual_seed(2))
    assert a.shape == x.shape and a.dtype == x.dtype
    assert 0 <= float(a.min()) and float(a.max()) <= 1
    assert torch.equal(a, b) and not torch.equal(a, c)
    # each image gets its own jitter: no two copies moved the same way
    diffs = (a - x).flatten(1).mean(1)
    assert len(set(np.round(diffs.numpy(), 6))) == len(x)


def test_zero_jitter_is_the_identity():
    x = _images()
    none = AugmentConfig(shift=0, zoom=0, brightness=0, colour=0, contrast=0)
    assert torch.allclose(augment(x, torch.Generator().manual_seed(0), none), x, atol=1e-5)


def test_shift_moves_content_by_the_configured_fraction():
    """A bright column at the centre lands within shift * side of where it was."""
    x = torch.zeros(64, 3, 32, 32)
    x[..., 16] = 1.0
    cfg = AugmentConfig(shift=0.125, zoom=0, brightness=0, colour=0, contrast=0)
    a = augment(x, torch.Generator().manual_seed(0), cfg)
    cols = a[:, 0].sum(1).argmax(1).float()  # (B,) brightest column of each copy
    assert float((cols - 16).abs().max()) <= 0.125 * 32 + 1
    assert float(cols.std()) > 1  # and the copies really moved, by different amounts


def test_colour_jitter_scales_channels_within_bounds():
    x = torch.full((200, 3, 8, 8), 0.5)
    cfg = AugmentConfig(shift=0, zoom=0, brightness=0.2, colour=0.1, contrast=0)
    a = augment(x, torch.Generator().manual_seed(0), cfg)
    ratio = a.mean(dim=(2, 3)) / 0.5  # (B, 3)
    assert float(ratio.min()) >= 0.8 * 0.9 - 1e-5 and float(ratio.max()) <= 1.2 * 1.1 + 1e-5
    assert float(ratio.std()) > 0.05


@pytest.mark.parametrize("objective", ["reconstruct", "augment"])
def test_train_vae_objectives_are_deterministic(objective):
    imgs = (np.random.default_rng(0).random((24, 16, 16, 3)) * 255).astype(np.uint8)
    cfg, fit_cfg = VAEConfig(latent=2, size=16, objective=objective), FitConfig(2, 8, 1e-3)

    def run():
        torch.manual_seed(5)  # V's initial weights and posterior noise (the stage seeds both)
        return train_vae(cfg, fit_cfg, imgs[:16], imgs[16:], torch.Generator().manual_seed(3))[1]

    runs = [run(), run()]
    assert np.array_equal(runs[0], runs[1])


def test_augment_objective_encodes_jittered_copies_in_training_only(monkeypatch):
    """`augment` feeds the encoder jittered copies while training and clean images when
    validating; `reconstruct` always feeds it the images themselves. The target is the
    original image either way."""
    imgs = (np.random.default_rng(0).random((8, 16, 16, 3)) * 255).astype(np.uint8)
    for objective, jittered_in_training in (("reconstruct", False), ("augment", True)):
        seen: list[tuple[bool, bool]] = []  # (training, encoder input is the clean batch)
        original_loss = VAE.loss

        def spy(self, x, view=None, _orig=original_loss, seen=seen):
            clean = view is None or torch.equal(view, x)
            seen.append((self.training, clean))
            return _orig(self, x, view)

        monkeypatch.setattr(VAE, "loss", spy)
        torch.manual_seed(0)
        cfg = VAEConfig(latent=2, size=16, objective=objective)
        train_vae(cfg, FitConfig(1, 4, 1e-3), imgs[:4], imgs[4:], torch.Generator().manual_seed(0))
        assert {clean for training, clean in seen if training} == {not jittered_in_training}
        assert {clean for training, clean in seen if not training} == {True}
        monkeypatch.undo()


def test_probe_confusions_names_the_most_confused_pair():
    """A fake V whose latent is the image's mean colour: states 0 and 1 look alike."""

    class MeanColour(torch.nn.Module):
        cfg = VAEConfig(latent=3, size=8)

        def __init__(self):
            super().__init__()
            self.unused = torch.nn.Parameter(torch.zeros(1))  # places it on the CPU

        def encode(self, x):
            m = x.mean(dim=(2, 3))
            return m, torch.zeros_like(m)

    def bank(colours, reps, seed):
        rng = np.random.default_rng(seed)
        imgs = np.concatenate([np.full((reps, 8, 8, 3), c, np.uint8) for c in colours])
        noisy = imgs.astype(int) + rng.integers(-3, 4, imgs.shape)
        return np.clip(noisy, 0, 255).astype(np.uint8), np.repeat(np.arange(len(colours)), reps)

    colours = [(100, 100, 100), (101, 100, 100), *[(20 * k, 0, 200) for k in range(10)]]
    val, vs = bank(colours, 20, 1)
    train, ts = bank(colours, 20, 2)
    pairs = probe_confusions(probe_predictions(MeanColour(), val, train, ts), vs)
    assert pairs and {pairs[0][0], pairs[0][1]} == {0, 1}
    assert 0 < pairs[0][2] <= 1
    assert all(t in (0, 1) and p in (0, 1) for t, p, _ in pairs)


def test_fixed_views_are_the_same_every_call_and_differ_from_each_other():
    """fixed_views draws from its own seed: the same K changes every call, whatever the
    global generator did, and the first K of a longer list (so K = 8 extends K = 4)."""
    from wmhri.augment import apply_jitter, fixed_views

    a = fixed_views(4)
    torch.rand(10)
    b, longer = fixed_views(4), fixed_views(8)
    for field in ("scale", "shift", "gain", "contrast"):
        assert torch.equal(getattr(a, field), getattr(b, field))
        assert torch.equal(getattr(a, field), getattr(longer, field)[:4])
    x = _images(n=1).repeat(4, 1, 1, 1)
    moved = apply_jitter(x, a).flatten(1)
    assert len({round(float(d), 6) for d in (moved - x.flatten(1)).mean(1)}) == 4


def test_augment_is_draw_jitter_then_apply_jitter():
    from wmhri.augment import apply_jitter, draw_jitter

    x = _images()
    a = augment(x, torch.Generator().manual_seed(5))
    b = apply_jitter(x, draw_jitter(len(x), torch.Generator().manual_seed(5)))
    assert torch.equal(a, b)
