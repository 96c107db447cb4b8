"""Efros-Leung non-parametric pixel synthesis (1999), exact; also hole filling."""
from ..._lazy import lazy_attributes

__getattr__ = lazy_attributes(__name__, {"efros_leung": (".core", "efros_leung")})
__all__ = ["efros_leung"]
