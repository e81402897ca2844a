"""minigan: a NumPy-only conditional DC-GAN for skeletal human motion on TSSI pseudo-images."""
__version__ = "0.1.0"
