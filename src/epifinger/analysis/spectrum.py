"""The front's height spectrum <|h_q|^2>: the roughness of h(x) mode by mode.

The front h(x) is :func:`epifinger.analysis.front.sheet_front`'s profile (the top of the sheet's
body in bins of 1 l0, its wall margins left out). Its fluctuation dh = h - <h> over the span
of the valid bins, of length L = N bin widths, is written as a sum of modes:

- **walled sides** (the default box): the even (cosine) series, dh(x_j) = sum_n a_n
  cos(q_n (x_j - x_0)) with q_n = pi n / L, n = 1 .. N - 1 (a DCT-II of the bins): the modes of a
  front that meets each end of its span without a jump, so the ends do not leak power into
  every mode as a periodic transform of a non-periodic profile would;
- **periodic sides**: the Fourier series over the box, q_n = 2 pi n / L, n = 1 .. N / 2.

``power`` [l0^2] is the one-sided power of each mode, normalised so that the powers sum to the
variance of h over the span (Parseval): a front h = A cos(q_n x) + const gives power A^2 / 2 at
mode n and nothing elsewhere.  A linear continuum theory of the flat front predicts each mode's
power to change as exp(2 omega(q) t) (:mod:`epifinger.continuum`), which is what the spectrum
over time (:meth:`Trajectory.height_spectrum <epifinger.analysis.frames.Trajectory>`) compares
with.  Bins inside the span without a front (a hole in the body reaching the top) are filled by
linear interpolation from their neighbours; a span of fewer than 4 bins gives no spectrum.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["HeightSpectrum", "height_spectrum", "profile_spectrum", "front_spectrum"]


@dataclass(frozen=True)
class HeightSpectrum:
    """The modes of one front: ``n`` (mode number), ``q`` [1/l0], ``power`` [l0^2], with the
    span's ``length`` L [l0], its ``variance`` [l0^2] and ``periodic`` (the series used)."""

    n: np.ndarray
    q: np.ndarray
    power: np.ndarray
    length: float
    variance: float
    periodic: bool

    def as_rows(self, time: float) -> list[dict]:
        """One dict per mode: ``time`` [t0], ``n``, ``q`` [1/l0], ``power`` [l0^2]."""
        return [{"time": float(time), "n": int(n), "q": float(q), "power": float(p)}
                for n, q, p in zip(self.n, self.q, self.power)]


def _dct2(y: np.ndarray) -> np.ndarray:
    """Unnormalised DCT-II, c_n = sum_j y_j cos(pi n (j + 1/2) / N), through the FFT of the
    even extension (no scipy.fft needed; exact to rounding)."""
    n = y.size
    ext = np.concatenate([y, y[::-1]])
    f = np.fft.rfft(ext)[:n]
    k = np.arange(n)
    return 0.5 * np.real(f * np.exp(-1j * np.pi * k / (2 * n)))


def height_spectrum(h, bin_width: float = 1.0, *, periodic: bool = False) -> HeightSpectrum:
    """The spectrum of a sampled front ``h`` [l0] (bins of ``bin_width`` [l0], equally spaced,
    ``nan`` for a bin without a front, filled by interpolation); see the module's doc.

    Raises ValueError for a bin width that is not > 0 or fewer than 4 finite bins.
    """
    bw = float(bin_width)
    if not np.isfinite(bw) or bw <= 0:
        raise ValueError(f"bin_width = {bin_width}: must be > 0 l0")
    h = np.asarray(h, np.float64).reshape(-1)
    ok = np.isfinite(h)
    if ok.sum() < 4:
        raise ValueError(f"a height spectrum needs at least 4 bins with a front, got {ok.sum()}")
    idx = np.arange(h.size)
    if not ok.all():
        h = np.interp(idx, idx[ok], h[ok], period=h.size if periodic else None)
    dh = h - h.mean()
    N = dh.size
    L = N * bw
    var = float(np.mean(dh * dh))
    if periodic:
        c = np.fft.rfft(dh) / N
        n = np.arange(1, N // 2 + 1)
        power = 2.0 * np.abs(c[1:N // 2 + 1]) ** 2
        if N % 2 == 0:  # the Nyquist mode has no partner at -n
            power[-1] *= 0.5
        q = 2.0 * np.pi * n / L
    else:
        c = _dct2(dh)
        n = np.arange(1, N)
        # dh_j = sum_n a_n cos(pi n (j + 1/2) / N) with a_n = 2 c_n / N; each cosine's mean
        # square over the bins is 1/2, so mode n carries a_n^2 / 2 of the variance
        power = 0.5 * (2.0 * c[1:] / N) ** 2
        q = np.pi * n / L
    return HeightSpectrum(n=n, q=q, power=power, length=L, variance=var,
                          periodic=bool(periodic))


def profile_spectrum(fp, periodic: bool) -> HeightSpectrum:
    """The height spectrum of a :class:`~epifinger.analysis.front.FrontProfile` (its valid
    bins, from the first to the last; the whole box when ``periodic``)."""
    v = np.flatnonzero(fp.valid)
    if v.size == 0:
        raise ValueError("the frame has no front (no valid bin)")
    h = fp.h if periodic else fp.h[v[0]:v[-1] + 1]
    return height_spectrum(h, fp.bin_width, periodic=periodic)


def front_spectrum(frame, **front_kw) -> HeightSpectrum:
    """The height spectrum of ``frame``'s front (:func:`~epifinger.analysis.front.sheet_front`
    with ``front_kw``; :func:`profile_spectrum`)."""
    from .front import sheet_front

    _, _, fp = sheet_front(frame, **front_kw)
    return profile_spectrum(fp, bool(frame.periodic_x))
