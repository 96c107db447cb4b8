"""Composition on top of the methods: material sets with one provenance, several
exemplars, provenance applied to other maps, and seamless tiles from photos."""
