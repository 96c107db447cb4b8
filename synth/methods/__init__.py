"""The synthesis methods, one package each, with the steps only that method uses.

Each package exports its public function (re-exported as ``synth.efros_leung``,
``synth.pixel_fast``, ``synth.quilt`` and ``synth.transfer``, ``synth.graphcut``);
``core`` holds the method's core for the skeleton in ``synth._method``.
"""
