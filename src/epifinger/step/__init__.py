"""One time step of the particle model, one stage per module.

From the bottom up: :mod:`.layout` (the parameter vectors ``P`` and ``Q``, the indices of
``State.ints``, the cell types, the return codes, the fixed chunking), :mod:`.laws` (the force
laws), :mod:`.neighbours` (the neighbour list and its bins), :mod:`.forces` (the force pass),
:mod:`.cells` (the cell pass: integration, faults, lengths, velocity memory, motility
switching, division flags), :mod:`.division` (divisions) and :mod:`.order`, which runs them
with the phenotype rules of ``epifinger.rules`` in the order of one step (its ``_advance``
docstring) and compiles the serial and parallel variants.

This file imports nothing, so that the rules and the state can import :mod:`.layout` without
pulling in the step.
"""
