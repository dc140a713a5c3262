"""Geometry layer: H-polytopes and their samplers, the conic programs (Clarabel)."""
