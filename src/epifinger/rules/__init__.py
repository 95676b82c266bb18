"""The model's rules, one file each, registered in the order their terms run.

Each file defines one ``step.terms.Rule``: its parameters (a named tuple made from the Config),
its force terms (summed into F and m by the force pass), its late terms (after the phenotype
stages) and its stages (passes the step's order calls by name):

- :mod:`.intracellular`: the intracellular force and the partner's contact inhibition;
- :mod:`.core`: the hard core of a cell (``cell.core``; on by default, scaled by the division
  threshold);
- :mod:`.adhesion`: adhesion/repulsion between cells and the contacts' contact inhibition;
- :mod:`.walls`: the walls;
- :mod:`.propulsion`: contact-inhibited propulsion;
- :mod:`.leaders`: eligibility and selection of leaders and the graded field (the ``leaders``
  stage), and the graded pull (a force term);
- :mod:`.boundary`: the quadrant count that makes and unmakes boundary cells (``boundary``);
- :mod:`.cable`: the cable's links (``links``) and the cable force (a late term);
- :mod:`.grid` (no rule): disk queries on the neighbour list's bins.

Importing this package registers them (``step.terms.register``); a rule of one's own is
registered after them the same way (docs/ARCHITECTURE.md, "How to add a rule").
"""

from ..step.terms import register
from . import adhesion, boundary, cable, core, intracellular, leaders, propulsion, walls

for _rule in (intracellular.RULE, core.RULE, adhesion.RULE, walls.RULE, propulsion.RULE,
              leaders.RULE, boundary.RULE, cable.RULE):
    register(_rule)
del _rule
