"""The paper's models: Appendix A's layer sequence and sizes, DC-GAN init, and torch twins in float64.

The torch twins are built here from torch.nn with the same module tree, so our `state_dict()`
loads into them with `torch.from_numpy` and nothing else.
"""
import numpy as np
import pytest

import minigan
from minigan.models import (
    ConvTransposeGenerator,
    Discriminator,
    Generator,
    dcgan_init,
    label_conv2d_backward,
    label_conv2d_forward,
    label_maps,
)
from minigan.models.torch_twin import twin_of
from minigan.nn import (
    BatchNorm2d,
    BCELoss,
    Conv2d,
    ConvTranspose2d,
    LeakyReLU,
    ReflectionPad2d,
    ReLU,
    Sigmoid,
    Tanh,
    Upsample,
    gradcheck,
    rel_error,
)
from minigan.nn.functional.conv import conv2d_backward, conv2d_forward

# (generator width, discriminator width, batch, classes): small, and the paper's sizes at batch 2.
SMALL = dict(g_width=32, d_width=8, batch=3, num_classes=5, dim_z=100)
PAPER = dict(g_width=512, d_width=64, batch=2, num_classes=60, dim_z=100)


def assert_close(ours, theirs, tol=1e-8, what=""):
    theirs = theirs.detach().numpy() if hasattr(theirs, "detach") else np.asarray(theirs)
    assert ours.shape == theirs.shape, what
    atol = tol * max(np.abs(theirs).max(), 1e-30)
    np.testing.assert_allclose(ours, theirs, rtol=tol, atol=atol, err_msg=what)


def batch(rng, n, dim_z, num_classes, dtype=np.float64):
    z = rng.standard_normal((n, dim_z)).astype(dtype)
    real = rng.uniform(-1, 1, (n, 3, 64, 64)).astype(dtype)
    g_labels = rng.integers(0, num_classes, n)
    d_labels = rng.integers(0, num_classes, n)
    return z, real, g_labels, d_labels


# -- Appendix A -------------------------------------------------------------------------------
def test_parameter_counts_of_the_paper():
    assert Generator().num_parameters() == 2_861_632
    assert Discriminator().num_parameters() == 2_827_008


def test_generator_layers_follow_appendix_a():
    G = Generator()
    assert isinstance(G.project, Conv2d) and G.project.bias is None
    assert G.project.weight.shape == (8192, 160, 1, 1)
    assert G.reshape.shape == (512, 4, 4)
    channels = [512, 256, 128, 64, 3]
    assert len(G.blocks) == 4
    for i, block in enumerate(G.blocks):
        types = [type(m) for m in block]
        tail = [Tanh] if i == 3 else [BatchNorm2d, ReLU]
        assert types == [Upsample, ReflectionPad2d, Conv2d] + tail
        up, pad, conv = block[0], block[1], block[2]
        assert up.scale_factor == 2 and up.mode == "bilinear"
        assert pad.padding == (1, 1, 1, 1)
        assert conv.weight.shape == (channels[i + 1], channels[i], 3, 3) and conv.bias is None
        assert conv.stride == (1, 1) and conv.padding == (0, 0)
        if i < 3:
            assert block[3].num_features == channels[i + 1]


def test_conv_transpose_generator_layers():
    G = ConvTransposeGenerator()
    channels = [512, 256, 128, 64, 3]
    for i, block in enumerate(G.blocks):
        conv = block[0]
        assert isinstance(conv, ConvTranspose2d) and conv.bias is None
        assert conv.weight.shape == (channels[i], channels[i + 1], 4, 4)
        assert conv.stride == (2, 2) and conv.padding == (1, 1)
        assert [type(m) for m in block][1:] == ([Tanh] if i == 3 else [BatchNorm2d, ReLU])


def test_discriminator_layers_follow_appendix_a():
    D = Discriminator()
    assert isinstance(D.stem, Conv2d) and D.stem.weight.shape == (64, 63, 4, 4)
    assert D.stem.stride == (2, 2) and D.stem.padding == (1, 1) and D.stem.bias is None
    assert isinstance(D.stem_act, LeakyReLU) and D.stem_act.negative_slope == 0.2
    widths = [64, 128, 256, 512]
    for b, block in enumerate(D.blocks):
        assert [type(m) for m in block] == [Conv2d, BatchNorm2d, LeakyReLU]
        conv = block[0]
        assert conv.weight.shape == (widths[b + 1], widths[b], 4, 4) and conv.bias is None
        assert conv.stride == (2, 2) and conv.padding == (1, 1)
        assert block[2].negative_slope == 0.2
    head = D.head[0]
    assert head.weight.shape == (1, 512, 4, 4) and head.stride == (1, 1) and head.padding == (0, 0)
    assert head.bias is None and isinstance(D.head[1], Sigmoid)


def test_output_shapes_and_ranges(rng):
    z, real, g_labels, d_labels = batch(rng, 3, 100, 5, np.float32)
    for G in (Generator(num_classes=5, width=32), ConvTransposeGenerator(num_classes=5, width=32)):
        images = G(z, g_labels)
        assert images.shape == (3, 3, 64, 64) and images.dtype == np.float32
        assert np.all(np.abs(images) < 1) and images.std() > 0
    prob = Discriminator(num_classes=5, width=8)(real, d_labels)
    assert prob.shape == (3,) and prob.dtype == np.float32
    assert np.all((prob > 0) & (prob < 1))


# -- initialisation and determinism -------------------------------------------------------------
def test_dcgan_init_statistics():
    G = Generator()
    w = G.project.weight.data  # 1.3M draws: the sample moments are within ~0.1% of the truth
    assert abs(w.mean()) < 1e-4 and abs(w.std() - 0.02) < 2e-4
    bn = np.concatenate([m.weight.data for m in G.modules() if isinstance(m, BatchNorm2d)])
    assert abs(bn.mean() - 1) < 0.005 and 0.015 < bn.std() < 0.025
    assert all(np.all(m.bias.data == 0) for m in G.modules() if isinstance(m, BatchNorm2d))
    D = Discriminator(num_classes=5, width=8)
    conv = D.blocks[2][0].weight.data
    assert abs(conv.std() - 0.02) < 1e-3
    # dcgan_init sets a conv bias to zero and draws again from a fresh rng.
    layer = Conv2d(4, 6, 3, bias=True, rng=np.random.default_rng(3))
    dcgan_init(layer, np.random.default_rng(3))
    assert np.all(layer.bias.data == 0) and layer.weight.dtype == np.float32


def test_same_seed_same_weights():
    for make in (lambda s: Generator(num_classes=5, width=32, rng=np.random.default_rng(s)),
                 lambda s: Discriminator(num_classes=5, width=8, rng=np.random.default_rng(s))):
        a, b, c = make(7).state_dict(), make(7).state_dict(), make(8).state_dict()
        assert all(np.array_equal(a[k], b[k]) for k in a)
        assert not np.array_equal(a["blocks.0.0.weight" if "stem.weight" in a else "project.weight"],
                                  c["blocks.0.0.weight" if "stem.weight" in c else "project.weight"])
    # Without rng, like torch: two models built in a row differ, and one manual_seed reproduces them.
    minigan.manual_seed(3)
    a, b = Generator(width=16).state_dict(), Generator(width=16).state_dict()
    assert not np.array_equal(a["project.weight"], b["project.weight"])
    minigan.manual_seed(3)
    a2 = Generator(width=16).state_dict()
    assert all(np.array_equal(a[k], a2[k]) for k in a)


# -- modes, dtypes, validation ----------------------------------------------------------------
def test_train_eval_double_reach_every_layer(rng):
    G = Generator(num_classes=5, width=32)
    G.eval()
    assert all(not m.training for m in G.modules())
    G.train()
    assert all(m.training for m in G.modules())
    G.double()
    assert all(p.dtype == np.float64 for p in G.parameters())
    z = rng.standard_normal((3, 100))
    labels = np.array([1, 4, 0])
    assert G(z, labels).dtype == np.float64
    # In eval mode BatchNorm uses running statistics: a sample does not depend on its batch.
    G.eval()
    assert np.allclose(G(z, labels)[:1], G(z[:1], labels[:1]), rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    "args, match",
    [
        ((np.zeros((2, 99), np.float32), np.array([0, 1])),
         r"Generator: expected z of shape \(N, 100\), got shape \(2, 99\)"),
        ((np.zeros((2, 100)), np.array([0, 1])), r"Generator: z dtype float64 does not match"),
        ((np.zeros((2, 100), np.float32), np.array([0.0, 1.0])), r"Generator: labels must be integer"),
        ((np.zeros((2, 100), np.float32), np.array([0, 5])), r"Generator: labels must lie in \[0, 5\)"),
        ((np.zeros((2, 100), np.float32), np.array([0, 1, 2])),
         r"Generator: expected labels of shape \(2,\)"),
    ],
)
def test_generator_rejects_bad_input(args, match):
    with pytest.raises(ValueError, match=match):
        Generator(num_classes=5, width=16)(*args)


@pytest.mark.parametrize(
    "args, match",
    [
        ((np.zeros((2, 3, 32, 32), np.float32), np.array([0, 1])),
         r"Discriminator: expected x of shape \(N, 3, 64, 64\), got shape \(2, 3, 32, 32\)"),
        ((np.zeros((2, 4, 64, 64), np.float32), np.array([0, 1])),
         r"Discriminator: expected x with 3 channels"),
        ((np.zeros((2, 3, 64, 64), np.float32), np.array([-1, 1])),
         r"Discriminator: labels must lie in \[0, 5\)"),
        ((np.zeros((2, 3, 64, 64), np.float32), np.array([[0, 1]])),
         r"Discriminator: expected labels of shape \(2,\)"),
    ],
)
def test_discriminator_rejects_bad_input(args, match):
    with pytest.raises(ValueError, match=match):
        Discriminator(num_classes=5, width=8)(*args)


# -- the label-map shortcut -------------------------------------------------------------------
@pytest.mark.parametrize("N, H, W, stride, padding", [(1, 9, 7, 2, 1), (3, 64, 64, 2, 1), (4, 10, 11, 1, 2)])
def test_label_conv_equals_conv_of_the_explicit_label_map(rng, N, H, W, stride, padding):
    K, Cx, O = 6, 3, 5
    x = rng.standard_normal((N, Cx, H, W))
    labels = rng.integers(0, K, N)
    weight = rng.standard_normal((O, Cx + K, 4, 4))
    out, cache = label_conv2d_forward(x, labels, weight, stride, padding)
    full = np.concatenate([x, label_maps(labels, K, (H, W), x.dtype)], axis=1)  # (N, Cx + K, H, W)
    ref, ref_cache = conv2d_forward(full, weight, None, stride, padding)
    assert rel_error(out, ref) < 1e-12
    dout = rng.standard_normal(out.shape)
    dx, dweight = label_conv2d_backward(dout, cache)
    dfull, ref_dweight, _ = conv2d_backward(dout, ref_cache)
    assert rel_error(dx, dfull[:, :Cx]) < 1e-12
    assert rel_error(dweight, ref_dweight) < 1e-12
    absent = np.setdiff1d(np.arange(K), labels)
    assert np.all(dweight[:, Cx + absent] == 0)


# -- torch twins --------------------------------------------------------------------------------
@pytest.mark.parametrize("make", [Generator, ConvTransposeGenerator,
                                  lambda **kw: Generator(upsample="nearest", **kw),
                                  lambda **kw: Generator(upsample="bilinear-h", **kw),
                                  lambda **kw: Generator(channels=(32, 24, 4, 8), **kw),
                                  lambda **kw: ConvTransposeGenerator(channels=(32, 8, 12, 4), **kw)],
                         ids=["upsample", "convtranspose", "nearest", "bilinear-h", "channels",
                              "convtranspose-channels"])
def test_generator_forward_and_backward_match_torch(torch, rng, make):
    G = make(num_classes=5, width=32).double()
    twin = twin_of(torch, G)
    z, _, labels, _ = batch(rng, 3, 100, 5)
    tz = torch.from_numpy(z).requires_grad_(True)
    out, tout = G(z, labels), twin(tz, torch.from_numpy(labels))
    assert_close(out, tout, what="G output")
    dout = rng.standard_normal(out.shape)
    dz = G.backward(dout)
    tout.backward(torch.from_numpy(dout))
    assert_close(dz, tz.grad, what="dz")
    tparams = dict(twin.named_parameters())
    for name, p in G.named_parameters():
        assert_close(p.grad, tparams[name].grad, what=name)


def test_float32_forward_matches_torch(torch, rng):
    G, D = Generator(num_classes=5, width=32), Discriminator(num_classes=5, width=8)
    z, real, g_labels, d_labels = batch(rng, 3, 100, 5, np.float32)
    tG, tD = twin_of(torch, G), twin_of(torch, D)
    assert_close(G(z, g_labels), tG(torch.from_numpy(z), torch.from_numpy(g_labels)), tol=1e-4)
    assert_close(D(real, d_labels), tD(torch.from_numpy(real), torch.from_numpy(d_labels)), tol=1e-4)


@pytest.mark.parametrize("sizes", [SMALL, PAPER], ids=["small", "paper"])
def test_one_training_step_matches_torch(torch, rng, sizes):
    """D step (BCE real + BCE fake) then G step (BCE of D(G(z)) against ones), gradients vs torch."""
    C = sizes["num_classes"]
    G = Generator(sizes["dim_z"], C, sizes["g_width"], rng=np.random.default_rng(1)).double()
    D = Discriminator(C, sizes["d_width"], rng=np.random.default_rng(2)).double()
    tG, tD = twin_of(torch, G), twin_of(torch, D)
    z, real, g_labels, d_labels = batch(rng, sizes["batch"], sizes["dim_z"], C)
    ones, zeros = np.ones(len(z)), np.zeros(len(z))
    bce, tbce = BCELoss(), torch.nn.BCELoss()
    tz = torch.from_numpy(z).requires_grad_(True)
    t_gl, t_dl = torch.from_numpy(g_labels), torch.from_numpy(d_labels)

    fake = G(z, g_labels)
    tfake = tG(tz, t_gl)
    tfake.retain_grad()
    assert_close(fake, tfake, what="G(z)")

    # D step: gradients of two losses accumulate, each forward with its own batch statistics.
    D.zero_grad()
    loss_real = bce(D(real, d_labels), ones)
    D.backward(bce.backward())
    loss_fake = bce(D(fake, g_labels), zeros)
    D.backward(bce.backward())
    t_real = tbce(tD(torch.from_numpy(real), t_dl), torch.ones(len(z), dtype=torch.float64))
    t_fake = tbce(tD(tfake.detach(), t_gl), torch.zeros(len(z), dtype=torch.float64))
    (t_real + t_fake).backward()
    assert_close(np.array([loss_real, loss_fake]), torch.stack([t_real, t_fake]), what="D losses")
    tparams = dict(tD.named_parameters())
    for name, p in D.named_parameters():
        assert_close(p.grad, tparams[name].grad, what=f"D step: {name}")

    # G step: the gradient flows through D into the image, then through G into z.
    G.zero_grad()
    tD.zero_grad()
    loss_g = bce(D(fake, g_labels), ones)
    dfake = D.backward(bce.backward())
    dz = G.backward(dfake)
    t_g = tbce(tD(tfake, t_gl), torch.ones(len(z), dtype=torch.float64))
    t_g.backward()
    assert_close(np.array(loss_g), t_g, what="G loss")
    assert_close(dfake, tfake.grad, what="dL/d(fake image)")
    assert_close(dz, tz.grad, what="dL/dz")
    tparams = dict(tG.named_parameters())
    for name, p in G.named_parameters():
        assert_close(p.grad, tparams[name].grad, what=f"G step: {name}")
    # Three D forwards and one G forward in train mode moved the running statistics the same way.
    for model, twin in ((G, tG), (D, tD)):
        tstate = twin.state_dict()
        for name, value in model.state_dict().items():
            assert_close(np.asarray(value, dtype=np.float64), tstate[name].double(), what=name)


# -- finite differences -------------------------------------------------------------------------
def test_discriminator_gradcheck(rng):
    D = Discriminator(num_classes=5, width=8, rng=np.random.default_rng(4)).double()
    for m in D.modules():  # random affine parameters, so BatchNorm's defaults hide nothing
        if isinstance(m, BatchNorm2d):
            m.weight.data = rng.uniform(0.5, 1.5, m.weight.shape)
            m.bias.data = rng.uniform(-0.5, 0.5, m.bias.shape)
    x = rng.uniform(-1, 1, (2, 3, 64, 64))
    # Each probed entry costs two forwards (~20 ms here): a few entries of each of the 10 tensors.
    errors = gradcheck(D, x, np.array([4, 0]), max_elements=3, seed=1)
    assert errors["input"] < 1e-6 and errors["stem.weight"] < 1e-6


def test_generator_gradcheck(rng):
    G = Generator(dim_z=6, num_classes=3, width=16, rng=np.random.default_rng(5)).double()
    z = rng.standard_normal((3, 6))
    errors = gradcheck(G, z, np.array([2, 0, 2]), max_elements=8, seed=2)
    assert set(errors) >= {"input", "project.weight", "blocks.0.2.weight", "blocks.3.2.weight"}


def test_parameter_grads_off_gives_the_same_input_gradient_and_leaves_grads_alone(rng):
    # The G step back-propagates through D with its weight-gradient products skipped: the input
    # gradient must be the same (up to the rounding of differently shaped products), and no
    # parameter of D may change its .grad.
    D = Discriminator(num_classes=5, width=8, projection=True, rng=np.random.default_rng(1), dtype=np.float64)
    x = rng.uniform(-1, 1, (4, 3, 64, 64))
    y = np.array([0, 3, 3, 1])
    dprob = rng.standard_normal(4)
    D(x, y)
    dx = D.backward(dprob)
    D.zero_grad()
    D(x, y)
    with D.parameter_grads_off():
        dx_off = D.backward(dprob)
    np.testing.assert_allclose(dx_off, dx, rtol=1e-10, atol=1e-13 * np.abs(dx).max())
    assert all(np.all(p.grad == 0) for p in D.parameters())
    assert all(m.parameter_grads for m in D.modules())  # restored after the block


def test_discriminator_without_input_grad_gives_the_same_parameter_grads(rng):
    D = Discriminator(num_classes=5, width=8, rng=np.random.default_rng(2), dtype=np.float64)
    x = rng.uniform(-1, 1, (4, 3, 64, 64))
    y = np.array([4, 0, 2, 2])
    dprob = rng.standard_normal(4)
    D(x, y)
    D.backward(dprob)
    grads = [p.grad.copy() for p in D.parameters()]
    D.zero_grad()
    D(x, y)
    assert D.backward(dprob, input_grad=False) is None
    for p, g in zip(D.parameters(), grads):
        np.testing.assert_array_equal(p.grad, g)


def test_generator_channels_replace_the_halving():
    G = Generator(dim_z=4, num_classes=5, width=32, channels=(32, 24, 4, 8), rng=np.random.default_rng(0))
    convs = [m for m in G.blocks.modules() if isinstance(m, Conv2d)]
    assert [(c.in_channels, c.out_channels) for c in convs] == [(32, 24), (24, 4), (4, 8), (8, 3)]
    assert G.config["channels"] == [32, 24, 4, 8] and "channels=(32, 24, 4, 8)" in G.extra_repr()
    assert G(np.zeros((2, 4), np.float32), np.array([0, 4])).shape == (2, 3, 64, 64)
    # The paper's halving: no "channels" in the config, so its checkpoints read as before.
    plain = Generator(dim_z=4, num_classes=5, width=32)
    assert plain.channels == (32, 16, 8, 4) and "channels" not in plain.config
    assert Generator(**plain.config).channels == plain.channels
    assert Generator(dim_z=4, num_classes=5, width=32, channels=(32, 16, 8, 4)).config == plain.config
    assert Generator(**G.config).channels == G.channels


@pytest.mark.parametrize("channels, message", [((32, 16, 8), "be four positive integers"),
                                               ((32, 16, 0, 4), "be four positive integers"),
                                               ((64, 16, 8, 4), r"start at the width \(32\)")])
def test_bad_generator_channels_are_named(channels, message):
    with pytest.raises(ValueError, match="Generator: channels must " + message):
        Generator(num_classes=5, width=32, channels=channels)


def test_train_config_checks_g_channels_as_the_generator_does():
    from minigan.train import TrainConfig, get_preset
    config = get_preset("tiny", g_channels=[160, 80, 16, 8])  # a list, as JSON gives it back
    assert config.g_channels == (160, 80, 16, 8) and config.width == 160
    assert TrainConfig.from_dict(config.to_dict()) == config
    for bad in [(160, 80, 16), (160, 80, True, 8), (160, 0, 16, 8)]:
        with pytest.raises(ValueError, match="TrainConfig: g_channels: channels must be four positive"):
            get_preset("tiny", g_channels=bad)
