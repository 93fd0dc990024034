"""The slosh estimator: find a slosh line in the reference error and learn the model's scale.

Most model errors of a tank's slosh are a scale on the schedule (a wrong tank
radius, fill level or axial acceleration moves the frequency by a factor that
changes slowly), and the schedule already knows how each pole drifts as the
tanks drain. So the estimator learns one scale ``s``: the estimated lowest pole
is ``s`` times the prior's lowest pole, and the notch on pole ``j`` sits at ``s``
times that pole's schedule (:mod:`slosh.gnc.placement`).

The signal is the reference error before the notch, ``r = u - y_m``: the
measured pitch rate less the rigid reference model's. It holds the slosh and
what the reference does not see (the rigid loop's answer to wind and gust,
sensor noise). A slosh mode is a *line* (damping 0.005-0.04); the rigid loop's
answer is broad. The estimator therefore looks for a narrow peak:

* **Scale cells.** For each scheduled pole ``j`` and each scale ``c`` of
  :data:`SCALES` (0.6-1.4), a cell demodulates ``r`` at the phase
  ``c * phi_j(t)``, ``phi_j = integral of 2 pi f_j dt``. A line at ``s f_j(t)``
  is a pure tone in that phase, so it stays in one cell however fast the tanks
  drain. The power of every cell is the Hann-windowed DFT over the last
  :data:`WINDOW_S` seconds of ``r`` (block means over :data:`BLOCK_S`, the
  anti-alias filter), recomputed before each chunk of the closed loop's steps
  (:data:`slosh.sim.closed_loop.CHUNK`, 1 s at 0.01 s).
* **A line, not a hump.** Each cell is tested by Thomson's harmonic F-test
  over :data:`TAPERS` Slepian tapers of time-bandwidth :data:`TAPERS_NW`
  (each cell sees +-NW / T = +-0.15 Hz): the tapers' spectra of a sinusoid are
  one complex amplitude times each taper's mean, while those of noise, of the
  rigid loop's broad answer to wind and of a short burst scatter from taper to
  taper. With no line, ``F`` follows an F distribution with 2 and
  ``2 TAPERS - 2`` degrees of freedom, whatever the colour of the noise; a
  cell is a line when ``F`` exceeds its :data:`F_LEVEL` quantile and the line's
  power stands :data:`LINE_RATIO` times above the band's floor (as a Hann
  periodogram of the window would show them, :func:`line_search`). The F-test peaks within about
  1 / T of the line, so it locates it too.
* **Not the loop's own.** Near the rigid loop's gain crossover the loop
  amplifies what the reference model does not see (its sensitivity peaks
  there): wind and gust put a narrow, coherent response in ``r`` that no
  F-test tells from a tank's. Cells below :data:`CROSSOVER_MARGIN` times the
  crossover (:class:`slosh.gnc.stability.Margins` ``w_pm``, scheduled with the
  gains) are left out; the placement keeps the notch above it anyway.
* **Which pole.** A line at cell ``c`` of pole ``j`` says ``s = c``; the same
  line seen in another pole's cells says another scale. The estimator takes the
  line of largest F (it adds up coherently in the cells of the pole whose
  schedule it follows), and among lines within 1 dB of it the one whose scale
  is nearest the current estimate (at the start, the prior: ``s = 1``). Where
  any pole's cells see a line at the current scale, lines elsewhere are not
  taken: they are that line read as another tank's.
* **Acquire and hold.** A line at a new scale (more than :data:`DEADBAND`
  from the estimate) is taken when it stands :data:`ACQUIRE_RATIO` above the
  floor at that scale (within :data:`DEADBAND`) in :data:`CONFIRM` updates in
  a row, so one noise peak does not move the notch; the scale is then that of
  the last of them. A line within :data:`DEADBAND` does not move it: in closed
  loop the line sits a few per cent off its open-loop pole. With no line the
  scale is held: the schedule carries the drift.

The estimator runs beside the compiled loop, between chunks of steps
(:func:`slosh.sim.closed_loop.fly_chunks`), vectorized over the flights of a
batch; the scale it returns multiplies the prior of the next chunk's steps.
It is causal: the scale of a step depends on the reference error of earlier
steps only.
"""

import copy
from dataclasses import dataclass

import numpy as np
from scipy import signal, stats

__all__ = ["SCALES", "BLOCK_S", "WINDOW_S", "LINE_RATIO", "TAPERS_NW", "TAPERS", "F_LEVEL", "DEADBAND",
           "ACQUIRE_RATIO", "CONFIRM", "CROSSOVER_MARGIN", "ScaleEstimator", "scale_cells",
           "line_search"]

SCALES = np.round(np.arange(0.6, 1.4 + 1e-9, 0.005), 6)
"""Scale cells, relative to each scheduled pole: a model error of -40 % to +40 %."""

BLOCK_S = 0.1
"""s: the reference error is averaged over blocks this long (10 Hz, far above the 2 Hz band's top)."""

WINDOW_S = 20.0
"""s: the cells' window."""

LINE_RATIO = 5.0
"""A peak is a line when it stands this many times above the median of its pole's cells."""

TAPERS_NW = 3.0
"""Time-bandwidth product of the Slepian tapers: each cell sees +-NW / :data:`WINDOW_S` = +-0.15 Hz."""

TAPERS = 5
"""Slepian tapers, ``2 NW - 1``."""

F_LEVEL = 0.999
"""Quantile of the F distribution (2 and ``2 TAPERS - 2`` degrees of freedom) a line's F-test must exceed."""

_F_CRITICAL = float(stats.f.ppf(F_LEVEL, 2, 2 * TAPERS - 2))

DEADBAND = 0.04
"""A line within this scale of the estimate does not move it: in closed loop a slosh line sits up to 4 %
off its open-loop pole (3.7-3.9 % on the slender test vehicle's nominal flight), which is the loop's doing,
not a model error."""

ACQUIRE_RATIO = 10.0
"""A line at a new scale must stand this many times above the floor to be acquired."""

CONFIRM = 3
"""Updates in a row that must find a new line at one scale before it is acquired."""

CROSSOVER_MARGIN = 1.15
"""Cells below this times the rigid loop's gain crossover are left out of the search."""

_TIE_DB = 1.0  # lines within 1 dB of the strongest compete on their distance to the estimate


def scale_cells(poles, dt, block):
    """Block phase of each scheduled pole.

    Parameters
    ----------
    poles : ndarray, shape ``(J, N)``
        Scheduled slosh poles at each step, Hz.
    dt : float
        Step, s.
    block : int
        Steps per block.

    Returns
    -------
    ndarray, shape ``(J, N // block)``
        ``phi_j`` at each block's centre, rad.
    """
    phase = 2 * np.pi * np.cumsum(poles, axis=1) * dt
    n = poles.shape[1] // block
    return phase[:, :n * block].reshape(len(poles), n, block).mean(axis=2)


def line_search(spectra, taper_means, window, allowed=None, by_power=False):
    """The strongest line of each flight's cells, per pole, by the harmonic F-test.

    Parameters
    ----------
    spectra : ndarray, complex, shape ``(B, TAPERS, J, K)``
        Each taper's spectrum of each cell (:data:`SCALES` along the last axis).
    taper_means : ndarray, shape ``(TAPERS,)``
        Each taper's sum over the window (zero for the odd tapers).
    window : int
        Samples in the window.
    allowed : ndarray of bool, shape ``(J, K)``, optional
        The cells a line may be found in (default all); the floor reads every cell.
    by_power : bool
        Among the cells whose ``F`` is a local maximum above the quantile, take
        the line of largest power rather than of largest ``F``: a mode that grows
        or decays over the window is less coherent than a steady harmonic of a
        weaker line, though far stronger.

    Returns
    -------
    found : ndarray of bool, shape ``(B, J)``
        The cell of largest ``F`` is a line: ``F`` above the :data:`F_LEVEL`
        quantile, a local maximum inside the range, and :data:`LINE_RATIO`
        above the floor.
    scale : ndarray, shape ``(B, J)``
        Its interpolated scale (NaN where none).
    f_value : ndarray, shape ``(B, J)``
        Its F statistic (NaN where none): which pole's cells see it best.
    strength : ndarray, shape ``(B, J)``
        The line's power in a Hann periodogram of the window over the floor: the
        median over the pole's cells of the noise spectrum the F-test leaves
        once each cell's line is taken out (so a strong line does not raise
        its own floor). A Hann window of ``W`` samples puts a line of
        amplitude ``a`` at ``(a / 2)^2 2 W / 3`` over unit-density noise.
    """
    tapers = spectra.shape[1]
    u2 = float(np.sum(taper_means**2))
    mu = np.einsum("k,bkjc->bjc", taper_means, spectra) / u2
    residual = np.sum(np.abs(spectra - mu[:, None] * taper_means[None, :, None, None]) ** 2, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        f_stat = (tapers - 1) * np.abs(mu) ** 2 * u2 / residual
    f_stat = np.nan_to_num(f_stat)
    floor = np.median(residual / (tapers - 1), axis=2)  # (B, J)
    line = np.abs(mu) ** 2 * (2 * window / 3)  # as a Hann periodogram of the window shows it
    k = f_stat.shape[2]
    ranked = f_stat
    if by_power:
        padded = np.pad(f_stat, ((0, 0), (0, 0), (1, 1)), constant_values=np.inf)
        candidate = (f_stat >= _F_CRITICAL) & (f_stat >= padded[..., :-2]) & (f_stat >= padded[..., 2:])
        ranked = np.where(candidate, line, np.where(candidate.any(axis=2, keepdims=True), -1.0, f_stat))
    peak = np.argmax(ranked if allowed is None else np.where(allowed[None], ranked, -1.0), axis=2)
    take = lambda a, i: np.take_along_axis(a, np.clip(i, 0, k - 1)[..., None], axis=2)[..., 0]  # noqa: E731
    top, left, right = take(f_stat, peak), take(f_stat, peak - 1), take(f_stat, peak + 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        strength = take(line, peak) / floor
        found = ((peak > 0) & (peak < k - 1) & (top >= left) & (top >= right) & (top >= _F_CRITICAL)
                 & (strength >= LINE_RATIO) & np.isfinite(strength))
        # parabola through the log F of the peak and its neighbours
        p0, p1, p2 = np.log(left), np.log(top), np.log(right)
        shift = np.clip(0.5 * (p0 - p2) / (p0 - 2 * p1 + p2), -0.5, 0.5)
    if allowed is not None:
        found &= np.take_along_axis(np.broadcast_to(allowed, f_stat.shape), peak[..., None], axis=2)[..., 0]
    step = SCALES[1] - SCALES[0]
    scale = np.where(found, SCALES[peak] + np.nan_to_num(shift) * step, np.nan)
    return found, scale, np.where(found, top, np.nan), np.where(found, strength, np.nan)


@dataclass
class ScaleEstimator:
    """The estimator of a batch of flights that share one prior, advanced chunk by chunk.

    Parameters
    ----------
    poles : ndarray, shape ``(J, N)``
        The prior's scheduled slosh poles at every step of the flight, Hz
        (:meth:`slosh.gnc.prior.SloshPrior.poles`), lowest first.
    dt : float
        Step, s.
    width : int
        Flights in the batch.
    crossover : ndarray, shape ``(N,)``, optional
        The rigid loop's gain crossover at every step, Hz; cells below
        :data:`CROSSOVER_MARGIN` times it are left out.
    line_ratio : ndarray, shape ``(J, len(SCALES), N)``, optional
        Where the closed loop puts the line of pole ``j`` when the model's
        frequencies are off by cell ``k``'s scale, over the pole
        (:func:`slosh.gnc.stability.line_ratio`); cell ``k`` then demodulates at
        ``SCALES[k] * line_ratio[j, k] * poles[j]``. Default 1: the line at
        the pole.
    block_s, window_s : float
        Block and window lengths, s (default :data:`BLOCK_S`, :data:`WINDOW_S`,
        for slosh lines below 2 Hz; a bending mode of a few hertz needs shorter
        blocks, :mod:`slosh.gnc.bending_filter`).
    deadband : float
        A line within this scale of the estimate does not move it (default
        :data:`DEADBAND`).
    by_power : bool
        Each pole's line is its cells' most powerful, not the most coherent
        (:func:`line_search`).
    span : float, optional
        Cells farther than this from scale 1 are left out of the search (the
        floor still reads them); default none.
    acquire_ratio : float
        A line at a new scale must stand this many times above the floor
        (default :data:`ACQUIRE_RATIO`).

    Attributes
    ----------
    scale : ndarray, shape ``(width,)``
        The current scale of each flight.
    """

    poles: np.ndarray
    dt: float
    width: int
    crossover: np.ndarray | None = None
    line_ratio: np.ndarray | None = None
    block_s: float = BLOCK_S
    window_s: float = WINDOW_S
    deadband: float = DEADBAND
    by_power: bool = False
    span: float | None = None
    acquire_ratio: float = ACQUIRE_RATIO

    def __post_init__(self):
        self.block = max(1, int(round(self.block_s / self.dt)))
        self.window = int(round(self.window_s / (self.block * self.dt)))
        poles = np.asarray(self.poles, float)
        phase = scale_cells(poles, self.dt, self.block)
        if self.line_ratio is None:
            angle = SCALES[None, :, None] * phase[:, None, :]
        else:
            lines = SCALES[None, :, None] * np.asarray(self.line_ratio, float) * poles[:, None, :]
            angle = scale_cells(lines.reshape(-1, poles.shape[1]), self.dt, self.block)
        # every cell's demodulating phasor at every block, once: shared by the flights and the updates; as
        # real cosine and sine tables, blocks along the rows, since real products are the fast ones in BLAS
        angle = angle.reshape(-1, phase.shape[1]).T
        self._cos, self._sin = np.ascontiguousarray(np.cos(angle)), np.ascontiguousarray(np.sin(angle))
        self._cells = (len(phase), SCALES.size)
        centre = slice(self.block // 2, None, self.block)
        self._poles_blocks = np.asarray(self.poles, float)[:, centre][:, :phase.shape[1]]
        self._crossover_blocks = (None if self.crossover is None
                                  else np.asarray(self.crossover, float)[centre][:phase.shape[1]])
        self._n_blocks = phase.shape[1]
        self._tapers = signal.windows.dpss(self.window, TAPERS_NW, TAPERS)  # (TAPERS, W), unit energy
        self._taper_means = self._tapers.sum(axis=1)
        self._start()

    def _start(self):
        self.scale = np.ones(self.width)
        self._pending = np.full(self.width, np.nan)
        self._count = np.zeros(self.width, int)

    def restarted(self, width):
        """The estimator of a new batch of ``width`` flights on the same prior, at its start.

        The demodulation tables are shared, not rebuilt: a campaign builds them once.

        Parameters
        ----------
        width : int

        Returns
        -------
        ScaleEstimator
        """
        new = copy.copy(self)
        new.width = int(width)
        new._start()
        return new

    def update(self, end, reference_error):
        """Take the reference error of steps up to ``end`` and return the scale for the next steps.

        Parameters
        ----------
        end : int
            Steps flown so far.
        reference_error : ndarray, shape ``(width, end)`` or ``(width, M)``
            ``r = u - y_m`` of the steps flown (the last ``M`` steps suffice:
            at least those since the last update).

        Returns
        -------
        ndarray, shape ``(width,)``
            The scale of each flight.
        """
        n_blocks = min(end // self.block, self._n_blocks)
        if n_blocks < self.window:
            return self.scale
        r = np.asarray(reference_error, float)
        first = n_blocks - self.window
        steps = r[:, r.shape[1] - (end - first * self.block):][:, :self.window * self.block]
        blocks = steps.reshape(self.width, self.window, self.block).mean(axis=2)
        blocks = np.where(np.isfinite(blocks), blocks, 0.0)
        blocks = blocks - blocks.mean(axis=1, keepdims=True)
        tapered = (blocks[:, None, :] * self._tapers[None]).reshape(-1, self.window)
        spectra = tapered @ self._cos[first:n_blocks] - 1j * (tapered @ self._sin[first:n_blocks])
        spectra = spectra.reshape((self.width, TAPERS) + self._cells)
        allowed = None if self.span is None else np.broadcast_to(np.abs(SCALES - 1) <= self.span + 1e-9, self._cells)
        if self._crossover_blocks is not None:
            lowest = CROSSOVER_MARGIN * self._crossover_blocks[n_blocks - 1]
            above = SCALES[None, :] * self._poles_blocks[:, n_blocks - 1, None] >= lowest
            allowed = above if allowed is None else allowed & above
        found, scale, f_value, strength = line_search(spectra, self._taper_means, self.window, allowed,
                                                      self.by_power)
        self._decide(found, scale, f_value, strength)
        return self.scale

    def _decide(self, found, scale, f_value, strength):
        # the poles' cells compete on F: each pole's floor is its own band's, so strengths are not comparable
        level = np.where(found, 10 * np.log10(np.where(found, f_value, 1.0)), -np.inf)
        # a line that some pole's cells place at the current scale explains what the others see elsewhere:
        # the same line read as another tank's says another scale, so it is followed, not jumped to
        consistent = found & (np.abs(np.nan_to_num(scale, nan=np.inf) - self.scale[:, None]) <= self.deadband)
        level = np.where(consistent.any(axis=1, keepdims=True) & ~consistent, -np.inf, level)
        found = found & np.isfinite(level)
        best = level.max(axis=1, keepdims=True)
        near = found & (level >= best - _TIE_DB)
        distance = np.where(near, np.abs(np.nan_to_num(scale) - self.scale[:, None]), np.inf)
        pick = np.argmin(distance, axis=1)
        any_line = near.any(axis=1)
        chosen = np.where(any_line, scale[np.arange(self.width), pick], np.nan)
        close = any_line & (np.abs(chosen - self.scale) <= self.deadband)
        strong = np.where(any_line, strength[np.arange(self.width), pick], 0.0) >= self.acquire_ratio
        far = any_line & ~close & strong
        same = far & (np.abs(chosen - self._pending) <= self.deadband)
        self._count = np.where(same, self._count + 1, np.where(far, 1, 0))
        self._pending = np.where(same, self._pending, np.where(far, chosen, np.nan))
        confirmed = self._count >= CONFIRM
        self.scale = np.where(confirmed, chosen, self.scale)
        self._count = np.where(confirmed, 0, self._count)
        self._pending = np.where(confirmed, np.nan, self._pending)
