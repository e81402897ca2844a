"""How much of the real data's joint speed and bone stretch is Kinect noise, not motion.

    python results/tiny_preset/noise_free.py        # rewrites noise_free.json beside this file

The tiny preset's data (200 per class, data seed 0) is prepared twice: as `minigan demo` trains on
it, and with its Kinect noise scaled to 0 (`prepare_synthetic(noise=0)`: every other draw, so every
motion, body and camera, is the same). Both test splits are decoded with the noisy data's codec and
measured as `minigan evaluate` measures the real side (`metrics.motion.motion_quality`).
"""
import json
import pathlib

from minigan.data.codec import Codec
from minigan.data.prepare import prepare_synthetic
from minigan.metrics.motion import motion_quality
from minigan.train import get_preset

HERE = pathlib.Path(__file__).resolve().parent


def measure():
    config = get_preset("tiny")
    out = {}
    for name, noise in (("with noise", 1.0), ("noise removed", 0.0)):
        data = prepare_synthetic(n_per_class=config.n_per_class, seed=config.data_seed, noise=noise,
                                 progress=False)
        if name == "with noise":
            codec = Codec.of(data)  # both decoded as the trained models' samples are
        out[name] = motion_quality(codec.decode(data.images[~data.is_train]))
    return out


def main():
    result = measure()
    (HERE / "noise_free.json").write_text(json.dumps(result, indent=1) + "\n")
    for name, m in result.items():
        print(f"{name:14s} bone std {m['bone_std_cm']:.3f} cm, mean joint speed {m['mean_mps']:.3f} m/s")
    print(f"wrote {HERE / 'noise_free.json'}")


if __name__ == "__main__":
    main()
