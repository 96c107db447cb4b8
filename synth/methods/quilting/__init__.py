"""Image quilting and texture transfer (Efros & Freeman 2001).

``core`` quilts, ``texture_transfer`` is section 3's texture transfer, ``boundary_cut`` the
minimum error boundary cut, ``masks`` hole filling and exemplar masks.
"""
from ..._lazy import lazy_attributes

__getattr__ = lazy_attributes(__name__, {"quilt": (".core", "quilt"), "transfer": (".texture_transfer", "transfer")})
__all__ = ["quilt", "transfer"]
