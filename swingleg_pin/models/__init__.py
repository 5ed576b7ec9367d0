"""Leg models: the URDF generator, the human leg and the loader."""
