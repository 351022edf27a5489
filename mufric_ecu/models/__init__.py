"""Packaged model files (the Song network's weights and normalisation)."""
