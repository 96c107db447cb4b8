"""Graph-cut textures (Kwatra, Schödl, Essa, Turk & Bobick 2003).

``core`` places patches and cuts seams, ``mincut`` solves the cuts (PyMaxflow,
networkx as the reference), ``wholepatch`` places the whole exemplar, ``guidance``
guided synthesis and graph-cut texture transfer.
"""
from ..._lazy import lazy_attributes

__getattr__ = lazy_attributes(__name__, {"graphcut": (".core", "graphcut")})
__all__ = ["graphcut"]
