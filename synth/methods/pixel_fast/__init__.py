"""Multiresolution k-coherence pixel synthesis in a PCA appearance space, for large outputs.

``core`` is the synthesizer (its validation and coarse-to-fine loop), ``levels`` the
pyramid and each level's tables, ``search`` the best-match search, ``correct`` the
correction passes, ``appearance`` the appearance space and neighbourhood projections,
``masks`` hole filling and exemplar masks across the pyramid.
"""
from ..._lazy import lazy_attributes

__getattr__ = lazy_attributes(__name__, {"pixel_fast": (".core", "pixel_fast")})
__all__ = ["pixel_fast"]
