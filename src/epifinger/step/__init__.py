"""One time step of the particle model, one stage per module.

From the bottom up: :mod:`.layout` (the kernel's named structures ``StepParams``, ``Tables``,
``StepState``, ``Scratch``, the indices of ``State.ints``, the cell types, the return codes,
the fixed chunking), :mod:`.laws` (the force laws), :mod:`.terms` (what a rule is, the
registry, the composition of the rules' terms), :mod:`.neighbours` (the neighbour list and its
bins), :mod:`.forces` (the force pass and the late pass: the rules' terms summed, and the one
integrator), :mod:`.cells` (the cell pass: integration, faults, lengths, velocity memory,
motility switching, division flags), :mod:`.division` (divisions) and :mod:`.order`, which
runs them with the rules' stages in the order of one step (its ``_advance`` docstring) and
compiles the serial and parallel variants for a given set of rules.

Nothing here imports ``epifinger.rules``: the rules (one file each, in ``rules/``) import this
package, and the engine gives them to :func:`.order.kernels`.  This file imports nothing, so
that the rules and the state can import :mod:`.layout` without pulling in the step.
"""
