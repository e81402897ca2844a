"""D's auxiliary classifier option (AC-GAN): D against its torch twin, the class loss in the step."""
import copy

import numpy as np

from minigan.models import Discriminator
from minigan.models.torch_twin import twin_of
from minigan.nn import BatchNorm2d, BCELoss, CrossEntropyLoss
from minigan.optim import Adam
from minigan.train import GANTrainer, get_preset, train_step


def _random_affine(D, rng):
    for m in D.modules():  # BatchNorm's default ones and zeros would hide a wrong affine gradient
        if isinstance(m, BatchNorm2d):
            m.weight.data = rng.uniform(0.5, 1.5, m.weight.shape)
            m.bias.data = rng.uniform(-0.5, 0.5, m.bias.shape)


def test_other_weights_are_the_same_with_and_without_the_classifier():
    plain = Discriminator(num_classes=5, width=8, projection=True, rng=np.random.default_rng(3)).state_dict()
    ac = Discriminator(num_classes=5, width=8, projection=True, classify=True,
                       rng=np.random.default_rng(3)).state_dict()
    assert set(ac) - set(plain) == {"aux.weight", "aux.bias"} and ac["aux.weight"].shape == (5, 8 * 8 * 16)
    for k, v in plain.items():
        np.testing.assert_array_equal(ac[k], v)


def test_classifier_discriminator_matches_torch(torch, rng):
    D = Discriminator(num_classes=3, width=8, projection=True, minibatch_std=4, classify=True,
                      rng=np.random.default_rng(6)).double()
    _random_affine(D, rng)
    twin = twin_of(torch, D)
    x = rng.uniform(-1, 1, (8, 3, 64, 64))
    labels = np.array([2, 0, 1, 2, 2, 0, 1, 1])
    target = np.array([1.0, 0.0] * 4)
    bce, ce = BCELoss(), CrossEntropyLoss()
    loss = bce(D(x, labels), target) + 0.7 * ce(D.class_logits, labels)
    dx = D.backward(bce.backward(), dclass=ce.backward(0.7))
    tx = torch.from_numpy(x).requires_grad_(True)
    tl = torch.from_numpy(labels)
    tprob = twin(tx, tl)
    tloss = (torch.nn.functional.binary_cross_entropy(tprob, torch.from_numpy(target))
             + 0.7 * torch.nn.functional.cross_entropy(twin.class_logits, tl))
    tloss.backward()
    np.testing.assert_allclose(loss, tloss.item(), rtol=1e-10)
    np.testing.assert_allclose(dx, tx.grad.numpy(), rtol=1e-8, atol=1e-8 * np.abs(dx).max())
    tparams = dict(twin.named_parameters())
    assert set(tparams) == {n for n, _ in D.named_parameters()}
    for name, p in D.named_parameters():
        t = tparams[name].grad.numpy()
        np.testing.assert_allclose(p.grad, t, rtol=1e-8, atol=1e-8 * np.abs(t).max(), err_msg=name)


def test_step_trains_the_classifier_on_real_labels_and_g_through_it(rng):
    config = get_preset("tiny", dim_z=4, width=8, d_width=2, batch_size=4, d_classify=1.0, dtype="float64")
    trainer = GANTrainer(config, 3)
    x = rng.uniform(-1, 1, (4, 3, 64, 64))
    y = np.array([0, 1, 2, 1])
    z = rng.standard_normal((4, 4))
    G0, D0 = copy.deepcopy(trainer.G), copy.deepcopy(trainer.D)
    train_step(trainer.G, trainer.D, trainer.opt_g, trainer.opt_d, trainer.criterion, x, y, z,
               class_weight=1.0)
    assert not np.array_equal(D0.aux.weight.data, trainer.D.aux.weight.data)
    # Without the class loss, the same step leaves a different G: the classifier's gradient reached it.
    G1, D1 = copy.deepcopy(G0), copy.deepcopy(D0)
    betas = (config.beta1, config.beta2)
    train_step(G1, D1, Adam(G1.parameters(), lr=config.lr, betas=betas),
               Adam(D1.parameters(), lr=config.lr, betas=betas), BCELoss(), x, y, z, class_weight=0.0)
    assert not np.allclose(G1.project.weight.data, trainer.G.project.weight.data)
