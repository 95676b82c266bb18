"""Mean squared displacement of the cell centres against the lag, over all time origins.

For a lag tau [t0] the displacement of a cell is that of its centre (the midpoint of its two
elements, :attr:`Frame.cell_centre <epifinger.analysis.frame.Frame>`) from a frame at t to the
frame at t + tau, the cell followed by its tag; every pair of frames whose times differ by tau
is an origin. The mean squared displacement is the mean over every (cell, origin) pair:

    MSD(tau) = sum over pairs of |r(t + tau) - r(t)|^2 / n_pairs(tau)    [l0^2]

- a cell counts at an origin when its tag is in both frames (a daughter, with its new tag, from
  the first frame that holds it; a dividing cell keeps its tag and goes on), and, with a
  selection (``cells``), when it is selected at the origin;
- across a periodic seam each track is unwrapped frame to frame by the minimum image, so a cell
  crossing the seam, or the box, keeps its distance travelled (the frames must be close enough
  that no cell moves Lx/2 between two of them);
- no mean motion is subtracted by default. ``subtract_mean=True`` subtracts the sheet's:
  from each displacement, the mean displacement over the same two frames of every cell present
  in both (``"selected"``: of the selected cells present in both);
- the local exponent ``alpha = d log MSD / d log tau`` (2 ballistic, 1 diffusive, 0 caged) is
  ``numpy.gradient`` of log MSD against log tau (second-order differences inside, one-sided at
  the ends; exact where MSD is a power law), over the lags with MSD > 0 (``nan`` elsewhere).

Lags are the differences of the frames' times, rounded to 1e-6 t0 so that the same lag from
different origins is one row; with frames every dt they are dt, 2 dt, ...

:func:`mean_squared_displacement` takes any sequence of frames (a
:class:`~epifinger.analysis.frames.Trajectory` or a list of
:class:`~epifinger.analysis.frame.Frame`); :meth:`Trajectory.msd
<epifinger.analysis.frames.Trajectory.msd>` calls it on a run's frames.
"""

from __future__ import annotations

from typing import Callable, Iterable

import numpy as np

__all__ = ["mean_squared_displacement", "local_exponent", "MSD_COLUMNS", "tracks"]

#: the columns of :func:`mean_squared_displacement`
MSD_COLUMNS = ("lag", "msd", "alpha", "n_pairs", "n_origins")

_LAG_DIGITS = 6  # lags rounded to 1e-6 t0


def _selector(cells):
    """``cells`` as a function of a frame giving its selected cell rows (None: every cell)."""
    if cells is None:
        return None
    if callable(cells):
        def sel(fr):
            m = np.asarray(cells(fr))
            if m.dtype == bool:
                if m.shape != (fr.n_cells,):
                    raise ValueError(f"cells(frame) gave a mask of shape {m.shape}: expected "
                                     f"one bool per cell ({fr.n_cells},)")
                return m
            out = np.zeros(fr.n_cells, bool)
            out[m.astype(np.int64)] = True
            return out
        return sel
    tags = np.unique(np.asarray(list(cells) if not isinstance(cells, np.ndarray) else cells,
                                np.int64))
    return lambda fr: np.isin(fr.cell_tag, tags)


def tracks(frames: Iterable, cells=None):
    """The cell-centre tracks of ``frames``, by tag, unwrapped across a periodic seam.

    Returns ``(times, tags, X, selected)``: times (F,) [t0], the sorted tags (T,), X (F, T, 2)
    [l0] (``nan`` where a tag is absent) and selected (F, T) bool (present and selected).
    """
    sel = _selector(cells)
    times, rows = [], []
    for fr in frames:
        tag = np.asarray(fr.cell_tag, np.int64)
        if np.unique(tag).size != tag.size:
            raise ValueError(f"frame at t = {fr.time:g} holds a tag twice: cells are followed "
                             "by their tags")
        s = np.ones(tag.size, bool) if sel is None else sel(fr)
        times.append(float(fr.time))
        rows.append((tag, np.asarray(fr.cell_centre, np.float64), s,
                     float(fr.Lx) if fr.periodic_x else None))
    F = len(times)
    all_tags = np.unique(np.concatenate([r[0] for r in rows])) if F else np.zeros(0, np.int64)
    T = all_tags.size
    X = np.full((F, T, 2), np.nan)
    S = np.zeros((F, T), bool)
    last_raw = np.full((T, 2), np.nan)  # each tag's last position in the box, and unwrapped
    last_unw = np.full((T, 2), np.nan)
    for f, (tag, c, s, Lx) in enumerate(rows):
        col = np.searchsorted(all_tags, tag)
        if Lx is None:
            X[f, col] = c
        else:
            seen = np.isfinite(last_raw[col, 0])
            step = c - last_raw[col]
            step[:, 0] -= Lx * np.round(step[:, 0] / Lx)
            u = c.copy()
            u[seen] = last_unw[col[seen]] + step[seen]
            X[f, col] = u
            last_unw[col] = u
        last_raw[col] = c
        S[f, col] = s
    return np.asarray(times), all_tags, X, S


def local_exponent(lag, msd) -> np.ndarray:
    """d log MSD / d log lag by ``numpy.gradient`` over the lags with MSD > 0 (``nan`` else)."""
    lag = np.asarray(lag, np.float64)
    msd = np.asarray(msd, np.float64)
    out = np.full(lag.shape, np.nan)
    ok = np.isfinite(msd) & (msd > 0) & (lag > 0)
    if ok.sum() >= 2:
        out[ok] = np.gradient(np.log(msd[ok]), np.log(lag[ok]))
    return out


def mean_squared_displacement(frames: Iterable, cells: Iterable[int] | Callable | None = None,
                              *, subtract_mean: bool | str = False,
                              max_lag: float | None = None):
    """The mean squared displacement of the cell centres against the lag (module docstring).

    Parameters
    ----------
    frames : iterable of Frame
        In time order (a :class:`~epifinger.analysis.frames.Trajectory`, a list of frames).
    cells : iterable of int, or callable, optional
        The cells measured: their tags (e.g. ``frame.cell_tag[finger.cells]``, the cells of a
        finger), or a function of a frame giving a bool mask (or the rows) of its selected cells,
        evaluated at each origin (e.g. ``lambda fr: fr.cell_centre[:, 1] < 20``: the cells in the
        bulk at the origin). Default: every cell.
    subtract_mean : bool or "selected"
        False (default): the displacements as they are. True: minus the mean displacement of
        every cell in both frames (the sheet's motion); ``"selected"``: of the selected ones.
    max_lag : float, optional
        The longest lag [t0] (default: the whole run).

    Returns
    -------
    pandas.DataFrame
        One row per lag > 0, in increasing order: ``lag`` [t0], ``msd`` [l0^2], ``alpha`` (the
        local exponent d log MSD / d log lag, dimensionless), ``n_pairs`` (the (cell, origin)
        pairs averaged over) and ``n_origins`` (the pairs of frames with that lag holding at
        least one); a lag without a pair has ``msd`` nan.
    """
    import pandas as pd

    if subtract_mean not in (False, True, "selected"):
        raise ValueError(f"subtract_mean={subtract_mean!r}: expected False, True or "
                         "'selected'")
    if max_lag is not None and not (float(max_lag) > 0):
        raise ValueError(f"max_lag = {max_lag}: must be a lag in t0 > 0")
    times, _, X, S = tracks(frames, cells)
    if len(times) > 1 and np.any(np.diff(times) <= 0):
        raise ValueError("the frames' times must increase")
    acc: dict[float, list] = {}
    F = len(times)
    for k in range(1, F):
        lags = times[k:] - times[:-k]
        use = np.ones(lags.size, bool) if max_lag is None else lags <= max_lag + 1e-9
        if not use.any():
            break  # the lags only grow with k
        d = X[k:][use] - X[:-k][use]  # (origins, T, 2)
        both = np.isfinite(d[..., 0])
        sel = both & S[:-k][use]
        if subtract_mean:
            ref = sel if subtract_mean == "selected" else both
            nref = ref.sum(axis=1)
            with np.errstate(invalid="ignore", divide="ignore"):
                mean = np.where(ref[..., None], d, 0.0).sum(axis=1) / nref[:, None]
            d = d - mean[:, None, :]
        sq = np.where(sel, (d ** 2).sum(axis=-1), 0.0).sum(axis=1)
        n = sel.sum(axis=1)
        for lag, s_, n_ in zip(np.round(lags[use], _LAG_DIGITS), sq, n):
            a = acc.setdefault(float(lag), [0.0, 0, 0])
            a[0] += float(s_)
            a[1] += int(n_)
            a[2] += int(n_ > 0)
    lag = np.array(sorted(acc), np.float64)
    tot = np.array([acc[v][0] for v in lag], np.float64)
    npairs = np.array([acc[v][1] for v in lag], np.int64)
    norig = np.array([acc[v][2] for v in lag], np.int64)
    with np.errstate(invalid="ignore", divide="ignore"):
        msd = np.where(npairs > 0, tot / np.maximum(npairs, 1), np.nan)
    return pd.DataFrame({"lag": lag, "msd": msd, "alpha": local_exponent(lag, msd),
                         "n_pairs": npairs, "n_origins": norig}, columns=list(MSD_COLUMNS))
