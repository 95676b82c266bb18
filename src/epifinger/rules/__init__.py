"""The phenotype rules of one step: leaders, graded followers, boundary cells, the cable.

Compiled (numba) passes that run between the force pass and the cell pass of
``step.order._advance`` once the strip is released (``ints[I_PHENO]``):

- :mod:`.grid`: disk queries on the neighbour list's bin grid (any radius);
- :mod:`.leaders`: eligibility of every leader, selection of new ones, the graded field
  ``g`` and the pull ``mext`` of the followers;
- :mod:`.boundary`: the quadrant count that makes and unmakes boundary cells;
- :mod:`.cable`: the cable's links (unhidden nearest neighbours) and the cable force.

Their parameters are the flat vector ``Q`` (indices ``Q_*`` in ``step/layout.py``), built by
``engine.build_phenotype_parameters``.
"""
