"""Graph-cut textures (Kwatra, Schödl, Essa, Turk & Bobick 2003).

``core`` runs the method, ``canvas`` places patches and cuts seams, ``refine``
picks the cells to re-patch and feathers, ``mincut`` solves the cuts (PyMaxflow,
networkx as the reference), ``wholepatch`` places the whole exemplar, ``guidance``
guided synthesis and graph-cut texture transfer.
"""
from ..._lazy import lazy_attributes

__getattr__ = lazy_attributes(__name__, {"graphcut": (".core", "graphcut")})
__all__ = ["graphcut"]
