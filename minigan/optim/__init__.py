"""Optimisers as objects with explicit, saveable state."""
from .adam import Adam

__all__ = ["Adam"]
