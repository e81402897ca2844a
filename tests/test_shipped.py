"""The shipped generator: a checkpoint without D or optimiser state that samples as its run did."""
import numpy as np
import pytest

import minigan
from minigan import sampling
from minigan.classifier import Classifier, shipped_classifier_path, train_classifier
from minigan.cli import main
from minigan.data.codec import Codec
from minigan.data.prepare import prepare_synthetic
from minigan.shipped import save_generator_only, shipped_generator, shipped_generator_path
from minigan.train import GANTrainer, codec_info, get_preset, load_checkpoint, save_checkpoint


@pytest.fixture(scope="module")
def data():
    return prepare_synthetic(n_per_class=3, actions=(9, 27), progress=False)


@pytest.fixture
def run(data, tmp_path):
    """(trainer, run folder): two steps of a small tiny-preset run, saved."""
    config = get_preset("tiny", dim_z=8, width=8, d_width=2, batch_size=4, seed=3, n_per_class=3)
    trainer = GANTrainer(config, data.num_classes, Codec.of(data))
    for _ in range(2):
        trainer.step(data.images[:4], data.labels[:4])
    trainer.epoch, trainer.iteration = 1, 2
    save_checkpoint(tmp_path / "run", trainer.to_checkpoint(codec_info(data)))
    return trainer, tmp_path / "run"


def test_generator_only_file_samples_like_the_run_and_holds_no_d(run, data, tmp_path):
    trainer, folder = run
    path = save_generator_only(folder, tmp_path / "g.npz")
    ck = load_checkpoint(path)
    assert ck.discriminator == {} and ck.opt_g == {} and ck.opt_d == {}
    assert ck.generator.keys() == trainer.G.state_dict().keys() and ck.generator_avg is not None
    assert (ck.epoch, ck.iteration) == (1, 2)
    assert path.stat().st_size < (folder / "checkpoint.npz").stat().st_size
    labels = np.array([0, 1, 1])
    G = minigan.train.load_generator(path)
    expected = sampling.sample(trainer.sampler(), labels, seed=4, codec=data)
    np.testing.assert_array_equal(sampling.sample(G, labels, seed=4), expected)
    G = minigan.train.load_generator(path, averaged=False)
    np.testing.assert_array_equal(sampling.sample(G, labels, seed=4),
                                  sampling.sample(trainer.G, labels, seed=4, codec=data))
    with pytest.raises(ValueError, match="must be a .npz file"):
        save_generator_only(folder, tmp_path / "g")


def test_evaluate_and_sample_commands_read_a_generator_only_file(run, data, tmp_path, capsys):
    _, folder = run
    path = save_generator_only(folder, tmp_path / "g.npz")
    data.save(tmp_path / "data.npz")
    clf_path = train_classifier(data, epochs=1, batch_size=4, progress=False).save(tmp_path / "clf.npz")
    rc = main(["evaluate", "--checkpoint", str(path), "--data", str(tmp_path / "data.npz"), "--classifier",
               str(clf_path), "--n-per-class", "2", "--json", str(tmp_path / "e.json")])
    assert rc == 0, capsys.readouterr().err
    assert "FID, class average" in capsys.readouterr().out
    rc = main(["sample", "--checkpoint", str(path), "--action", "27", "--n", "2", "--no-gif",
               "--out", str(tmp_path / "samples")])
    assert rc == 0 and (tmp_path / "samples").is_dir(), capsys.readouterr().err


def test_shipped_generator_is_small_and_its_samples_are_recognised():
    path = shipped_generator_path()
    # G and its average at width 96, no D, no Adam moments: ~1.04 MB (the run's checkpoint: 2.75 MB).
    assert path.name == "generator_tiny.npz" and path.stat().st_size < 1_200_000
    ck = load_checkpoint(path)
    assert ck.discriminator == {} and ck.config["preset"] == "tiny"
    G = minigan.shipped_generator()
    classifier = Classifier.load(shipped_classifier_path())
    # The shipped classifier knows every synthetic action; the generator, the demo's subset of them.
    known = [int(a) for a in classifier.meta["actions"]]
    rows = [known.index(int(a)) for a in G.codec.actions]
    labels = np.repeat(np.arange(len(rows)), 20)  # (20 C,)
    images = sampling.generate_images(G, labels, seed=0)  # (20 C, 3, 64, 64)
    # Its kinematic output re-encodes G's tanh image: near [-1, 1], no longer bounded by it exactly.
    assert G.kinematic is not None and np.all(np.isfinite(images)) and np.abs(images).max() <= 1.1
    motions = sampling.sample(G, labels[:3], seed=0)  # (3, 100, 25, 3)
    assert motions.shape == (3, 100, 25, 3) and np.all(np.isfinite(motions))
    # data_samples/README.md records 0.967 of 250 samples per class recognised (0.97 of these 20 per
    # class: 194 of 200, fourteen above the bar; a rounding of another CPU can flip the closest calls,
    # one sample each); the preset before's seed 0 recognised 0.962, an untrained G about chance (0.1).
    seen = classifier.adapt(images, G.codec.scaler)  # on the classifier's own scale
    predicted = np.argmax(classifier.logits(seen)[:, rows], axis=1)  # (20 C,)
    accuracy = float(np.mean(predicted == labels))
    assert accuracy >= 0.9, f"shipped generator: {accuracy:.2f} of its samples recognised"
    assert not np.array_equal(shipped_generator(averaged=False).project.weight.data, G.project.weight.data)
