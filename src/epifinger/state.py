"""The state of a tissue as a struct of arrays, with spare capacity that grows outside the step.

Cell ``c`` owns elements ``2c`` and ``2c + 1`` (its partner is ``i ^ 1``), so a cell is never an
object and the partner needs no look-up.  ``front[c]`` says which of the two slots is the front.
Per-element arrays have ``2 * capacity`` rows, per-cell arrays ``capacity``; only the first
``n_cells`` cells are live.  Scalars that the compiled step changes live in the int64 array
``ints`` (named indices below) so that the kernel can update them in place.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# The cell types and the indices of State.ints are the step's layout (step/layout.py).
from .step.layout import StepState
from .step.layout import (  # noqa: F401  (re-exported: the engine reads them from here)
    BOUNDARY, DL_WIDTH, I_BOUNDARY_OFF, I_CABLE_OFF, I_CAB_BROKEN, I_CURSOR, I_DEFERRED,
    I_DEMOTED, I_DEM_BEHIND, I_DEM_FRONT, I_ERR_CELL, I_ERR_CODE, I_LEADERS_OFF, I_NBR_NEED,
    I_NBUILDS, I_NCAP, I_NCELLS, I_NDIVLOG, I_NEXT_TAG, I_NLIMIT, I_NLINKS, I_NZONES, I_PHENO,
    I_PHENO_STEP, I_REBUILD, I_REMOVED, I_SELECTED, I_SORTED, I_STEP, I_WALL_TOP, LEADER,
    MAX_LINKS, MAX_ZONES, N_INTS, REGULAR, TYPE_NAMES,
)

PER_ELEMENT = ("x", "v", "m", "T", "g", "mext", "xref", "links")
PER_CELL = ("ctype", "motile", "front", "vm", "tag", "parent", "clen", "rcc", "invrcc",
            "rcc_ref", "status", "divflag")
#: the fill value of new rows (0 for the others): no link, no parent
_FILL = {"links": -1, "parent": -1}


@dataclass
class State:
    """Positions and every per-element and per-cell variable of the tissue.

    Attributes (E = 2 * capacity elements, C = capacity cells)
    ----------
    x : (E, 2) float64, element positions [l0]
    v : (E, 2) float64, element velocities of the last step [l0/t0]
    m : (E, 2) float64, contact-inhibited propulsion of the last step [F0]
    T : (E, 2) float64, traction T = xi v - m of the last step [F0]
    g : (E,) float64, graded (follower) value in [0, 1]
    mext : (E, 2) float64, propulsion not regulated by contact inhibition (graded pull) [F0]
    xref : (E, 2) float64, positions at the last neighbour-list build [l0]
    links : (E, 3) int32, the elements this element is linked to by the cable (-1: none);
        symmetric (k in links[i] exactly when i in links[k])
    ctype : (C,) int32, cell type id (REGULAR, BOUNDARY, LEADER)
    motile : (C,) uint8, 1 for a motile cell
    front : (C,) uint8, which slot (0 or 1) holds the front element
    vm : (C, 2) float64, velocity memory (moving average of the centre velocity) [l0/t0]
    tag : (C,) int64, unique cell id (a daughter gets a new one)
    parent : (C,) int64, the tag of the cell a daughter was born from (-1: a cell of the initial
        tissue, or of a checkpoint written before the lineage was kept)
    clen : (C,) float64, cell length l [l0]
    rcc : (C,) float64, the cell's interaction range clamp(R_cc_factor l, R_cc_min, R_cc_max) [l0]
    invrcc : (C,) float64, 1 / rcc (both are kept: the pair loop needs both, divisions cost)
    rcc_ref : (C,) float64, rcc at the last neighbour-list build [l0]
    status : (C,) int32, fault code of the last step (0: fine)
    divflag : (C,) uint8, 1 if the cell divides in this step
    ints : (N_INTS,) int64, kernel-updated scalars (I_* indices)
    rng_buf : (B,) float64, uniforms drawn from the run's Generator, consumed by the step
    divlog : (D, 4) float64, divisions not yet written to the trajectory: centre x, y [l0],
        the mother's tag and the daughter's tag (columns ``DL_*`` of step/layout.py)
    nbr : (E, K) int32, neighbour list (other cells' elements within R_cc_max + skin)
    nn : (E,) int32, neighbour counts
    zones : (MAX_ZONES, 3) float64, disks (x, y, radius) where no new leader may be selected;
        the first ints[I_NZONES] rows are in use
    """

    x: np.ndarray
    v: np.ndarray
    m: np.ndarray
    T: np.ndarray
    g: np.ndarray
    mext: np.ndarray
    xref: np.ndarray
    links: np.ndarray
    ctype: np.ndarray
    motile: np.ndarray
    front: np.ndarray
    vm: np.ndarray
    tag: np.ndarray
    parent: np.ndarray
    clen: np.ndarray
    rcc: np.ndarray
    invrcc: np.ndarray
    rcc_ref: np.ndarray
    status: np.ndarray
    divflag: np.ndarray
    ints: np.ndarray
    rng_buf: np.ndarray
    divlog: np.ndarray
    nbr: np.ndarray
    nn: np.ndarray
    zones: np.ndarray

    # ------------------------------------------------------------------ construction
    @classmethod
    def empty(cls, capacity: int, rng_size: int = 1 << 16, divlog_size: int = 1024,
              nbr_width: int = 32) -> State:
        E, C = 2 * capacity, capacity
        z2 = lambda n: np.zeros((n, 2))  # noqa: E731
        return cls(
            x=z2(E), v=z2(E), m=z2(E), T=z2(E), g=np.zeros(E), mext=z2(E), xref=z2(E),
            links=np.full((E, MAX_LINKS), -1, np.int32),
            ctype=np.zeros(C, np.int32), motile=np.zeros(C, np.uint8),
            front=np.zeros(C, np.uint8), vm=z2(C), tag=np.zeros(C, np.int64),
            parent=np.full(C, -1, np.int64),
            clen=np.zeros(C), rcc=np.ones(C), invrcc=np.ones(C), rcc_ref=np.ones(C),
            status=np.zeros(C, np.int32),
            divflag=np.zeros(C, np.uint8), ints=np.zeros(N_INTS, np.int64),
            rng_buf=np.zeros(rng_size), divlog=np.zeros((divlog_size, DL_WIDTH)),
            nbr=np.zeros((E, nbr_width), np.int32), nn=np.zeros(E, np.int32),
            zones=np.zeros((MAX_ZONES, 3)),
        )

    @classmethod
    def from_cells(cls, front_pos: np.ndarray, rear_pos: np.ndarray, spare: float = 0.5,
                   **kw) -> State:
        """A state of regular, non-motile cells with the given element positions, shape (n, 2)."""
        n = len(front_pos)
        cap = max(16, int(n * (1 + spare)) + 256)
        s = cls.empty(cap, **kw)
        s.x[0:2 * n:2] = front_pos
        s.x[1:2 * n:2] = rear_pos
        s.tag[:n] = np.arange(n)
        s.ints[I_NCELLS] = n
        s.ints[I_NEXT_TAG] = n
        s.ints[I_REBUILD] = 1
        s.ints[I_WALL_TOP] = 1
        s.ints[I_SORTED] = -1
        return s

    # ------------------------------------------------------------------ views
    @property
    def n_cells(self) -> int:
        return int(self.ints[I_NCELLS])

    @property
    def n_elements(self) -> int:
        return 2 * self.n_cells

    @property
    def capacity(self) -> int:
        return len(self.ctype)

    @property
    def step(self) -> int:
        return int(self.ints[I_STEP])

    # ------------------------------------------------------------------ growth
    def grow(self, capacity: int) -> None:
        """Enlarge the per-cell and per-element arrays to ``capacity`` cells (outside the step)."""
        if capacity <= self.capacity:
            return
        for name in PER_ELEMENT + PER_CELL:
            a = getattr(self, name)
            rows = 2 * capacity if name in PER_ELEMENT else capacity
            b = np.full((rows,) + a.shape[1:], _FILL.get(name, 0), a.dtype)
            b[: len(a)] = a
            setattr(self, name, b)
        nbr = np.zeros((2 * capacity, self.nbr.shape[1]), np.int32)
        nbr[: len(self.nbr)] = self.nbr
        self.nbr = nbr
        nn = np.zeros(2 * capacity, np.int32)
        nn[: len(self.nn)] = self.nn
        self.nn = nn

    def widen_neighbors(self, width: int) -> None:
        """Allow ``width`` neighbours per element; the list is rebuilt at the next step."""
        self.nbr = np.zeros((len(self.nbr), width), np.int32)
        self.ints[I_REBUILD] = 1

    def grow_divlog(self, size: int) -> None:
        d = np.zeros((size, DL_WIDTH))
        d[: len(self.divlog)] = self.divlog
        self.divlog = d

    # ------------------------------------------------------------------ (de)serialisation
    def arrays(self) -> StepState:
        """The arrays the compiled step reads and writes, as its named structure (views)."""
        return StepState(*(getattr(self, f) for f in StepState._fields))

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The exact live state as plain arrays (what a checkpoint stores)."""
        n = self.n_cells
        out = {name: getattr(self, name)[: 2 * n].copy() for name in PER_ELEMENT}
        out.update({name: getattr(self, name)[:n].copy() for name in PER_CELL})
        out["ints"] = self.ints.copy()
        out["rng_buf"] = self.rng_buf.copy()
        out["divlog"] = self.divlog[: self.ints[I_NDIVLOG]].copy()
        out["nbr_width"] = np.array([self.nbr.shape[1]])
        out["zones"] = self.zones[: self.ints[I_NZONES]].copy()
        return out

    @classmethod
    def from_arrays(cls, a: dict[str, np.ndarray], spare: float = 0.5) -> State:
        n = int(a["ints"][I_NCELLS])
        cap = max(16, int(n * (1 + spare)) + 256)
        s = cls.empty(cap, rng_size=len(a["rng_buf"]),
                      divlog_size=max(1024, 2 * len(a["divlog"])),
                      nbr_width=int(a["nbr_width"][0]))
        for name in PER_ELEMENT + PER_CELL:
            if name in a:  # older files have no cable links, no parents: none (-1)
                getattr(s, name)[: len(a[name])] = a[name]
        s.ints[: len(a["ints"])] = a["ints"]
        if "zones" in a:
            s.zones[: len(a["zones"])] = a["zones"]
        s.rng_buf[:] = a["rng_buf"]
        old = np.asarray(a["divlog"])
        s.divlog[: len(old), : old.shape[1]] = old
        s.divlog[: len(old), old.shape[1]:] = -1  # an older (D, 2) log: tags unknown
        return s

    def permute_cells(self, perm: np.ndarray) -> None:
        """Reorder the live cells (and their elements) as ``perm``; the list must be rebuilt."""
        n = self.n_cells
        eperm = np.empty(2 * n, np.int64)
        eperm[0::2] = 2 * perm
        eperm[1::2] = 2 * perm + 1
        for name in PER_CELL:
            a = getattr(self, name)
            a[:n] = a[:n][perm]
        for name in PER_ELEMENT:
            a = getattr(self, name)
            a[: 2 * n] = a[: 2 * n][eperm]
        # cable links name elements: renumber them (element eperm[k] is now element k)
        new_index = np.empty(2 * n, np.int32)
        new_index[eperm] = np.arange(2 * n, dtype=np.int32)
        lk = self.links[: 2 * n]
        has = lk >= 0
        lk[has] = new_index[lk[has]]
        self.ints[I_REBUILD] = 1

