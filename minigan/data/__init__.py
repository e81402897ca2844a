"""Skeleton data: NTU RGB+D readers, the embedded synthetic dataset, TSSI pseudo-images, prepared caches."""
