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
  anti-alias filter), recomputed every :data:`UPDATE_S`.
* **A line, not a hump.** The peak of a pole's cells is a line when it is a
  local maximum, stands :data:`LINE_RATIO` times above the median of those
  cells (the band's floor) and :data:`WIDTH_RATIO` times above the mean power
  between one and two :data:`WIDTH_HZ` either side of it. The rigid loop's
  answer to wind (damping 0.2-0.5) is a hump whose power 0.15-0.3 Hz away is
  still a good part of its peak, so it fails the last test; a slosh line
  passes it.
* **Which pole.** A line at cell ``c`` of pole ``j`` says ``s = c``; the same
  line seen in another pole's cells says another scale. The estimator takes the
  strongest line, and among lines within 1 dB of it the one whose scale is
  nearest the current estimate (at the start, the prior: ``s = 1``).
* **Acquire, follow, hold.** A line at a new scale (more than
  :data:`FOLLOW_RANGE` from the estimate) is taken when it stands
  :data:`ACQUIRE_RATIO` above the floor at that scale in :data:`CONFIRM`
  updates in a row, so one noise peak does not move the notch.
  Within that range the estimate follows the line's interpolated peak with gain
  :data:`FOLLOW_GAIN` per update. With no line the scale is held: the schedule
  carries the drift.

The estimator runs beside the compiled loop, between chunks of steps
(:func:`slosh.sim.closed_loop.fly_chunks`), vectorized over the flights of a
batch; the scale it returns multiplies the prior of the next chunk's steps.
It is causal: the scale of a step depends on the reference error of earlier
steps only.
"""

from dataclasses import dataclass

import numpy as np

__all__ = ["SCALES", "BLOCK_S", "WINDOW_S", "UPDATE_S", "LINE_RATIO", "WIDTH_HZ", "WIDTH_RATIO", "FOLLOW_RANGE",
           "FOLLOW_GAIN", "ACQUIRE_RATIO", "CONFIRM", "ScaleEstimator", "scale_cells",
           "line_search"]

SCALES = np.round(np.arange(0.6, 1.4 + 1e-9, 0.005), 6)
"""Scale cells, relative to each scheduled pole: a model error of -40 % to +40 %."""

BLOCK_S = 0.1
"""s: the reference error is averaged over blocks this long (10 Hz, far above the 2 Hz band's top)."""

WINDOW_S = 20.0
"""s: the cells' Hann window; 0.1 Hz from the main lobe's peak to its null."""

UPDATE_S = 1.0
"""s: the cells are recomputed this often."""

LINE_RATIO = 10.0
"""A peak is a line when it stands this many times above the median of its pole's cells."""

WIDTH_HZ = 0.15
"""Hz: where the width of a peak is tested (past the 20 s window's main lobe, 0.1 Hz)."""

WIDTH_RATIO = 10.0
"""A line's peak stands this many times above the mean power one to two :data:`WIDTH_HZ` either side."""

FOLLOW_RANGE = 0.05
"""A line within this scale of the estimate is followed; one farther away must be confirmed."""

FOLLOW_GAIN = 0.5
"""Per-update gain of the estimate toward a followed line's scale."""

ACQUIRE_RATIO = 20.0
"""A line at a new scale must stand this many times above the floor to be acquired."""

CONFIRM = 3
"""Updates in a row that must find a new line at one scale before it is acquired."""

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


def line_search(power, poles_now):
    """The strongest narrow line of each flight's cells, per pole.

    Parameters
    ----------
    power : ndarray, shape ``(B, J, K)``
        Power of each cell (:data:`SCALES` along the last axis).
    poles_now : ndarray, shape ``(J,)``
        The scheduled poles at the window's end, Hz (the width test in Hz).

    Returns
    -------
    found : ndarray of bool, shape ``(B, J)``
        A line passes every test: a local maximum of the power, inside the
        range, :data:`LINE_RATIO` above the floor, and :data:`WIDTH_RATIO`
        above the mean power between one and two :data:`WIDTH_HZ` away.
    scale : ndarray, shape ``(B, J)``
        Its interpolated scale (NaN where none).
    strength : ndarray, shape ``(B, J)``
        Its peak over the median of the pole's cells.
    """
    b, j, k = power.shape
    floor = np.median(power, axis=2)
    peak = np.argmax(power, axis=2)
    top = np.take_along_axis(power, peak[..., None], axis=2)[..., 0]
    left = np.take_along_axis(power, np.clip(peak - 1, 0, k - 1)[..., None], axis=2)[..., 0]
    right = np.take_along_axis(power, np.clip(peak + 1, 0, k - 1)[..., None], axis=2)[..., 0]
    step = SCALES[1] - SCALES[0]
    # the width test, in cells of each pole: WIDTH_HZ is a different scale on each; the mean over the
    # ring between one and two WIDTH_HZ either side averages the noise of single cells out
    offset = np.maximum(1, np.round(WIDTH_HZ / np.maximum(poles_now, 1e-6) / step).astype(int))
    distance = np.abs(np.arange(k)[None, None, :] - peak[..., None])
    ring = (distance >= offset[None, :, None]) & (distance <= 2 * offset[None, :, None])
    side = np.sum(power * ring, axis=2) / np.maximum(ring.sum(axis=2), 1)
    inside = (peak > 0) & (peak < k - 1) & (top >= left) & (top >= right)  # a local maximum, not a slope
    with np.errstate(divide="ignore", invalid="ignore"):
        strength = top / floor
        found = inside & (strength >= LINE_RATIO) & (side * WIDTH_RATIO <= top) & np.isfinite(strength)
        # parabola through the log power of the peak and its neighbours
        p0, p1, p2 = np.log(left), np.log(top), np.log(right)
        shift = np.clip(0.5 * (p0 - p2) / (p0 - 2 * p1 + p2), -0.5, 0.5)
    scale = np.where(found, SCALES[peak] + np.nan_to_num(shift) * step, np.nan)
    return found, scale, np.where(found, strength, np.nan)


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

    Attributes
    ----------
    scale : ndarray, shape ``(width,)``
        The current scale of each flight.
    history : list of ndarray
        The scale after each update, one ``(width,)`` array per update.
    """

    poles: np.ndarray
    dt: float
    width: int

    def __post_init__(self):
        self.block = max(1, int(round(BLOCK_S / self.dt)))
        self.window = int(round(WINDOW_S / (self.block * self.dt)))
        phase = scale_cells(np.asarray(self.poles, float), self.dt, self.block)
        self._poles_blocks = np.asarray(self.poles, float)[:, self.block // 2::self.block][:, :phase.shape[1]]
        # every cell's demodulating phasor at every block, once: shared by the flights and the updates
        self._kernel = np.exp(-1j * SCALES[None, :, None] * phase[:, None, :]).reshape(-1, phase.shape[1])
        self._cells = (len(phase), SCALES.size)
        self._n_blocks = phase.shape[1]
        self._taper = np.hanning(self.window + 2)[1:-1]
        self.scale = np.ones(self.width)
        self._pending = np.full(self.width, np.nan)
        self._count = np.zeros(self.width, int)
        self.history = []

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
            self.history.append(self.scale.copy())
            return self.scale
        r = np.asarray(reference_error, float)
        first = n_blocks - self.window
        steps = r[:, r.shape[1] - (end - first * self.block):][:, :self.window * self.block]
        blocks = steps.reshape(self.width, self.window, self.block).mean(axis=2)
        blocks = np.where(np.isfinite(blocks), blocks, 0.0)
        blocks = (blocks - blocks.mean(axis=1, keepdims=True)) * self._taper
        power = np.abs(blocks @ self._kernel[:, first:n_blocks].T).reshape((self.width,) + self._cells) ** 2
        found, scale, strength = line_search(power, self._poles_blocks[:, n_blocks - 1])
        self._decide(found, scale, strength)
        self.history.append(self.scale.copy())
        return self.scale

    def _decide(self, found, scale, strength):
        level = np.where(found, 10 * np.log10(np.where(found, strength, 1.0)), -np.inf)
        best = level.max(axis=1, keepdims=True)
        near = found & (level >= best - _TIE_DB)
        distance = np.where(near, np.abs(np.nan_to_num(scale) - self.scale[:, None]), np.inf)
        pick = np.argmin(distance, axis=1)
        any_line = near.any(axis=1)
        chosen = np.where(any_line, scale[np.arange(self.width), pick], np.nan)
        close = any_line & (np.abs(chosen - self.scale) <= FOLLOW_RANGE)
        strong = np.where(any_line, strength[np.arange(self.width), pick], 0.0) >= ACQUIRE_RATIO
        far = any_line & ~close & strong
        same = far & (np.abs(chosen - self._pending) <= FOLLOW_RANGE)
        self._count = np.where(same, self._count + 1, np.where(far, 1, 0))
        self._pending = np.where(same, self._pending, np.where(far, chosen, np.nan))
        confirmed = self._count >= CONFIRM
        self.scale = np.where(close, self.scale + FOLLOW_GAIN * (chosen - self.scale), self.scale)
        self.scale = np.where(confirmed, chosen, self.scale)
        self._count = np.where(confirmed, 0, self._count)
        self._pending = np.where(confirmed, np.nan, self._pending)
