"""Algorithm steps shared by several methods: block placement costs, seam costs from
provenance, masks, gradient-domain seam blending and row bands for bounded memory."""
