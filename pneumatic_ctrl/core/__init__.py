"""Foundations shared by every layer: compilation options, errors, registries, declared fields and signals."""
