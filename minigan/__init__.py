"""minigan: a NumPy-only conditional DC-GAN for skeletal human motion on TSSI pseudo-images.

    >>> import minigan
    >>> motions = minigan.sample(generator, labels=[0, 0, 3])   # (3, 100, 25, 3) metres
"""
__version__ = "0.1.0"

__all__ = ["sample", "__version__"]


def __getattr__(name):
    # Imported on first use, so `minigan --help` does not load the models.
    if name == "sample":
        from .sampling import sample

        return sample
    raise AttributeError(f"module 'minigan' has no attribute {name!r}")
