"""The closed-loop flight: the step of :mod:`slosh.sim.loop` flown over a flight, chunk by chunk.

A flight is the loop's step repeated over the per-step inputs of
:mod:`slosh.sim.inputs`. On the compiled path the step is looped over a chunk of
:data:`CHUNK` steps with ``mapaccum``, mapped over a batch of flights and
compiled to C (:func:`compiled_flight`); :func:`fly_chunks` calls it chunk after
chunk, and between chunks the ``adaptive`` case's estimator
(:mod:`slosh.gnc.estimator`) reads the reference error flown so far and scales
the prior of the next chunk; a tracking bending filter's estimator
(:class:`BendingTracking`) moves the next chunk's bending notch the same way. The NumPy path runs the same step code step by
step. :func:`run_cases` flies the cases of a scenario; a flight that leaves
the envelope is cut there (:class:`Divergence`).
"""

import dataclasses
from dataclasses import dataclass
from functools import cache

import numpy as np
from threadpoolctl import ThreadpoolController

from slosh.gnc.bending_filter import notch_sections
from slosh.gnc.estimator import SCALES, ScaleEstimator
from slosh.plant import Plant
from slosh.sim.inputs import case_inputs, flight_inputs, initial_state
from slosh.sim.loop import (
    CASES,
    PLACED,
    Loop,
    casadi_ops,
    make_loop,
    numpy_ops,
    scenario_bending_filter,
    scenario_placement,
    step,
    step_code,
    step_function,
)

__all__ = ["numpy_flight", "Divergence", "Flight", "CHUNK", "compiled_flight", "Estimation", "estimation",
           "BendingTracking", "bending_tracking", "fly_chunks", "envelope", "finish", "run_cases", "run"]

_BLAS = ThreadpoolController()  # inspected once: each threadpool_limits() scans the loaded libraries again


@dataclass(frozen=True)
class Divergence:
    """Where a flight left the physical envelope.

    Attributes
    ----------
    t : float
        Time, s.
    state : str
        Name of the state (or loop state) that left it.
    value : float
        Its value there.
    rule : str
        The envelope rule broken.
    """

    t: float
    state: str
    value: float
    rule: str

    def __str__(self):
        return f"diverged at t = {self.t:.2f} s: {self.state} = {self.value:.4g} ({self.rule})"


@dataclass(frozen=True)
class Flight:
    """One case flown: states and outputs at the start of each step.

    Attributes
    ----------
    case : str
    t : ndarray, shape ``(N,)``
    states : ndarray, shape ``(n_state, N)``
        Loop state at ``t``; rows laid out by ``Loop.state_layout``.
    outputs : ndarray, shape ``(len(Loop.OUTPUTS), N)``
        Signals computed at ``t``.
    slosh_frequency : ndarray, shape ``(modes, N)``
        True slosh frequency of each mode, Hz.
    loop : Loop
    divergence : Divergence or None
        Set when the flight left the envelope; the arrays stop there.
    bending_notch : ndarray, shape ``(N,)``, or None
        The bending notch's frequency as flown, Hz (a tracking filter's
        estimate times the schedule); None without a bending notch.
    """

    case: str
    t: np.ndarray
    states: np.ndarray
    outputs: np.ndarray
    slosh_frequency: np.ndarray
    loop: Loop
    divergence: Divergence | None = None
    bending_notch: np.ndarray | None = None

    def part(self, name):
        """Rows of one part of the loop state.

        Parameters
        ----------
        name : str
            A name of ``Loop.state_layout`` (``"x"``, ``"act"``, ...).

        Returns
        -------
        ndarray, shape ``(size, N)``
        """
        return self.loop.state_parts(self.states)[name]

    def output(self, name):
        """One row of ``outputs``.

        Parameters
        ----------
        name : str
            A name of ``Loop.OUTPUTS``.

        Returns
        -------
        ndarray, shape ``(N,)``
        """
        return self.outputs[Loop.OUTPUTS.index(name)]

    def notches(self, times):
        """The notches this flight flew at ``times``, as the frozen-time analyses take them.

        Parameters
        ----------
        times : ndarray, shape ``(T,)``
            Flight times, s.

        Returns
        -------
        dict
            ``hz``: the slosh notch's applied frequency, shape ``(T,)`` (Hz; NaN
            past the flight's end); ``notch``: per time, a tuple of it, empty for
            the PID alone; ``rho``: its width, shape ``(T,)``; ``bending_hz``: the
            bending notch's frequency, shape ``(T,)``, and ``imu``: its sections,
            shape ``(T, 1, 5)`` (:func:`slosh.gnc.stability.flexible_margins`),
            both None without a bending notch.
        """
        times = np.asarray(times, float)
        hz = np.interp(times, self.t, self.output("f_notch"), right=np.nan)
        bending_hz = imu = None
        if self.bending_notch is not None:
            bending_hz = np.interp(times, self.t, self.bending_notch)
            rho = self.loop.bending_filter.at(times)[1]
            imu = notch_sections(bending_hz, rho, self.loop.bending_filter.dt)[:, None, :]
        return {"hz": hz, "notch": [() for _ in times] if self.case == "pid" else [(float(v),) for v in hz],
                "rho": self.loop.notch_shape(times)[1], "bending_hz": bending_hz, "imu": imu}


CHUNK = 100  # steps per compiled call: the C does not depend on the flight's length


@cache
def _compiled_flight(loop, modes, bending, width):
    from slosh.compiled import compiled

    name = f"closed_loop_{loop.case}" + (f"_b{bending}" if bending else "")
    one = step_function(loop, casadi_ops(Plant(modes, bending)), name)
    chunk = one.mapaccum(f"{name}_chunk", CHUNK)
    return compiled(chunk if width == 1 else chunk.map(width, "serial"))


def compiled_flight(loop, plant, width=1):
    """``casadi.Function`` running :data:`CHUNK` steps of ``width`` flights, compiled to C.

    Built once per process and ``(loop, modes, bending, width)``; the C library is cached on
    disk by :func:`slosh.compiled.compiled` (CasADi's VM without a C compiler).

    Parameters
    ----------
    loop : Loop
    plant : slosh.plant.Plant
        The loop's (``loop.plant``: rigid or flexible).
    width : int
        Flights per call (``map`` over them, serial); each flight's column is
        computed by the same step code, so a flight does not depend on its batch.

    Returns
    -------
    casadi.Function
        ``(state (n_s, width), inputs (n_in, CHUNK * width)) -> (states after each
        step (n_s, CHUNK * width), outputs (n_out, CHUNK * width))``; the columns
        of flight ``b`` are ``b * CHUNK .. (b + 1) * CHUNK - 1``.
    """
    return _compiled_flight(loop, plant.modes, plant.bending, int(width))


@dataclass
class Estimation:
    """The link between a batch's chunk loop and its :class:`slosh.gnc.estimator.ScaleEstimator`.

    Attributes
    ----------
    estimator : slosh.gnc.estimator.ScaleEstimator
    row : int
        The ``f_prior`` row of the per-step inputs, which the scale multiplies.
    adapts : ndarray of bool, shape ``(B,)``
        Which flights of the batch adapt (the ``scheduled`` and ``informed``
        cases fly the same step code beside them, unscaled).
    """

    estimator: object
    row: int
    adapts: np.ndarray

    def scale(self, k, outputs):
        """The scale of the steps from ``k`` on, from the outputs of the steps before.

        Parameters
        ----------
        k : int
            Steps flown.
        outputs : ndarray, shape ``(B, N, len(Loop.OUTPUTS))``
            The outputs so far (steps ``0 .. k - 1`` are read).

        Returns
        -------
        ndarray, shape ``(B,)``
        """
        if k == 0:
            scale = self.estimator.scale
        else:
            span = min(k, self.estimator.window * self.estimator.block + CHUNK)
            scale = self.estimator.update(k, outputs[:, k - span:k, Loop.OUTPUTS.index("r")])
        return np.where(self.adapts, scale, 1.0)

    def batch(self, width):
        """This estimation for a batch of ``width`` flights of one adaptive loop, at its start.

        Parameters
        ----------
        width : int

        Returns
        -------
        Estimation
        """
        return Estimation(self.estimator.restarted(width), self.row, np.ones(width, bool))


def estimation(loops, t):
    """The estimation of a batch of flights, or None if none of them adapts.

    Parameters
    ----------
    loops : sequence of Loop, length ``B``
        The loops of the batch (one step code); the ``adaptive`` ones adapt.
    t : ndarray, shape ``(N,)``
        Step times, s.

    Returns
    -------
    Estimation or None
    """
    adapts = np.array([loop.case == "adaptive" for loop in loops])
    if not adapts.any():
        return None
    loop = loops[int(np.argmax(adapts))]
    t_c, hz = loop.crossover
    ok = np.isfinite(hz)
    crossover = np.interp(t, t_c[ok], hz[ok]) if ok.any() else None
    ratio = None if loop.lines is None else loop.lines.at(t, SCALES)
    return Estimation(ScaleEstimator(loop.prior.poles(t), loop.dt, len(loops), crossover, ratio),
                      int(loop.input_rows("f_prior")[0]), adapts)


@dataclass
class BendingTracking:
    """The link between a batch's chunk loop and a tracking bending filter's estimator.

    Before each chunk the estimator (:meth:`slosh.gnc.bending_filter.BendingFilter.tracker`)
    reads the reference error ``r`` flown so far, whose sensed rate holds the
    bending line (the bending notch acts on the command, after it), and the
    chunk's ``bend_f`` inputs become the filter's sections at the scale found.
    Where the scale moves, it moves to the pole whose closed-loop line rings
    where the line was seen (:attr:`slosh.gnc.bending_filter.BendingFilter.lines`, with the notch
    offset from the mode as it was: the table's notch on the model, the line
    seen relative to the old scale).

    Attributes
    ----------
    estimator : slosh.gnc.estimator.ScaleEstimator
    bending_filter : slosh.gnc.bending_filter.BendingFilter
    rows : ndarray of int, shape ``(5,)``
        The ``bend_f`` rows of the per-step inputs.
    t : ndarray, shape ``(N,)``
        Step times, s.
    scales : list of ndarray
        The scale of each chunk flown so far, ``(B,)`` each.

    After a move the scale holds for a whole estimator window, since until
    then the window holds the line that the notch where it was let ring.
    """

    estimator: object
    bending_filter: object
    rows: np.ndarray
    t: np.ndarray
    scales: list = dataclasses.field(default_factory=list)

    def __post_init__(self):
        self.moved_at = np.full(self.estimator.width, -np.inf)  # the step each flight's notch last moved at

    def apply(self, k, outputs, arg):
        """Set the ``bend_f`` rows of the chunk from step ``k`` from the outputs of the steps before.

        Parameters
        ----------
        k : int
            Steps flown.
        outputs : ndarray, shape ``(B, N, len(Loop.OUTPUTS))``
            The outputs so far (steps ``0 .. k - 1`` are read).
        arg : ndarray, shape ``(B, M, n_in)``
            The chunk's inputs, written in place (steps ``k .. k + M - 1``; past
            the flight's end the last step's sections).
        """
        before = np.array(self.estimator.scale, float)
        window = self.estimator.window * self.estimator.block
        if k > 0:
            self.estimator.update(k, outputs[:, k - min(k, window + CHUNK):k, Loop.OUTPUTS.index("r")])
        scale = self.estimator.scale
        # until a whole window has been flown with the moved notch, the window still holds the line the old
        # notch let ring: it says nothing of where the mode is now
        scale[k - self.moved_at < window] = before[k - self.moved_at < window]
        moved = scale != before
        if moved.any() and self.bending_filter.lines is not None:
            # the line was seen with the notch at the old scale: the notch goes to the pole that rings there
            scale[moved] = before[moved] * self.bending_filter.lines.pole_of(self.t[k], scale[moved] / before[moved])
        self.moved_at[moved] = k
        self.scales.append(np.array(scale, float))
        steps = np.minimum(np.arange(k, k + arg.shape[1]), self.t.size - 1)
        arg[:, :, self.rows] = self.bending_filter.scaled_sections(self.t[steps], scale)

    def notch(self, n):
        """The bending notch's frequency as flown at each of the first ``n`` steps, Hz.

        Parameters
        ----------
        n : int

        Returns
        -------
        ndarray, shape ``(B, m)``
            ``m = n``, or fewer when the batch stopped early (no flight finite).
        """
        per_step = np.repeat(np.array(self.scales).T, CHUNK, axis=1)[:, :n]
        return per_step * self.bending_filter.at(self.t[:per_step.shape[1]])[0][None]

    def batch(self, width):
        """This tracking for a batch of ``width`` flights, at its start (the estimator's tables shared).

        Parameters
        ----------
        width : int

        Returns
        -------
        BendingTracking
        """
        return BendingTracking(self.estimator.restarted(width), self.bending_filter, self.rows, self.t)


def bending_tracking(loops, t):
    """The bending-notch tracking of a batch of flights, or None if their bending filter does not track.

    Parameters
    ----------
    loops : sequence of Loop, length ``B``
        The loops of the batch; they share one bending filter.
    t : ndarray, shape ``(N,)``
        Step times, s.

    Returns
    -------
    BendingTracking or None
    """
    flt = loops[0].bending_filter
    if flt is None or not flt.tracking:
        return None
    return BendingTracking(flt.tracker(t, len(loops)), flt, loops[0].input_rows("bend_f"), np.asarray(t, float))


def fly_chunks(function, x0, inputs, progress=None, out=None, estimator=None, tracking=None):
    """Fly ``B`` flights through a :func:`compiled_flight` function, chunk by chunk.

    The one chunk loop of the project (single flights and Monte Carlo batches): the
    function is called through ``casadi.Function.buffer()`` straight into NumPy
    arrays, no ``casadi.DM`` on the way.

    Parameters
    ----------
    function : casadi.Function
        From ``compiled_flight(loop, plant, width=B)``.
    x0 : ndarray, shape ``(B, n_s)``
        Initial loop states.
    inputs : ndarray, shape ``(B, N, n_in)``
        Per-step inputs of each flight (step-major: ``inputs[b, k]`` is step ``k``).
    progress : callable, optional
        Called with the fraction done after each chunk.
    out : tuple of ndarray, optional
        ``(states, outputs)`` arrays of the shapes returned, to write into (a
        Monte Carlo worker reuses them from chunk to chunk).
    estimator : Estimation, optional
        The ``adaptive`` case's estimator: before each chunk it reads the
        reference error flown so far and scales the chunk's ``f_prior`` rows.
    tracking : BendingTracking, optional
        A tracking bending filter: before each chunk it sets the chunk's
        ``bend_f`` rows.

    Returns
    -------
    states : ndarray, shape ``(B, N, n_s)``
        Loop state at the start of each step.
    outputs : ndarray, shape ``(B, N, len(Loop.OUTPUTS))``
        Signals computed at each step. Once no flight of the batch is finite any
        more the rest is NaN.
    """
    width, n, n_in = inputs.shape
    state = np.array(x0, dtype=float, order="C")
    arg = np.empty((width, CHUNK, n_in))
    xs = np.empty((width, CHUNK, state.shape[1]))
    outs = np.empty((width, CHUNK, function.size1_out(1)))
    buffer, evaluate = function.buffer()
    for i, a in enumerate((state, arg)):
        buffer.set_arg(i, memoryview(a))
    for i, r in enumerate((xs, outs)):
        buffer.set_res(i, memoryview(r))
    states, outputs = out or (np.empty((width, n, state.shape[1])), np.empty((width, n, outs.shape[2])))
    # one BLAS thread: the estimators' products between chunks are small (tens of rows), and a multithreaded
    # BLAS runs them a hundred times slower on a busy machine
    with _BLAS.limit(limits=1, user_api="blas"):
        for k in range(0, n, CHUNK):
            m = min(CHUNK, n - k)
            arg[:, :m] = inputs[:, k:k + m]
            arg[:, m:] = inputs[:, n - 1:n]  # the last chunk is padded with the last step's inputs
            if estimator is not None:
                arg[:, :, estimator.row] *= estimator.scale(k, outputs)[:, None]
            if tracking is not None:
                tracking.apply(k, outputs, arg)
            states[:, k] = state
            evaluate()
            states[:, k + 1:k + m] = xs[:, :m - 1]
            outputs[:, k:k + m] = outs[:, :m]
            state[:] = xs[:, m - 1]
            if progress:
                progress((k + m) / n)
            if not np.isfinite(state).all(axis=1).any():
                states[:, k + m:] = np.nan
                outputs[:, k + m:] = np.nan
                break
    return states, outputs


def envelope(flight_states, loop, plant, t):
    """First departure of a flight from the physical envelope.

    Parameters
    ----------
    flight_states : ndarray, shape ``(n_s, N)``
        Loop states at ``t`` (rows by ``Loop.state_layout``); a transposed
        step-major array is read as such, without a copy.
    loop : Loop
    plant : slosh.plant.Plant
    t : ndarray, shape ``(N,)``

    Returns
    -------
    (int, Divergence) or None
        The first step where a state is not finite, a body rate exceeds 2 rad/s
        or a slosh displacement 5 m, and what happened there; None if never.
    """
    steps = flight_states.T  # (N, n_s)
    names = plant.state_names
    checks = [(plant.index("rates"), 2.0, "body rate beyond 2 rad/s"), (plant.index("e"), 5.0,
                                                                       "slosh displacement beyond 5 m")]
    bad = ~np.isfinite(steps).all(axis=1)
    hits = []
    if bad.any():
        first = int(np.argmax(bad))
        row = int(np.argmax(~np.isfinite(steps[first])))
        label = names[row] if row < loop.n_x else f"loop state {row}"
        hits.append((first, Divergence(float(t[first]), label, float(steps[first, row]), "not finite")))
    for rows, bound, rule in checks:
        over = np.abs(steps[:, rows]) > bound  # NaN compares false
        if over.any():
            k = int(np.argmax(over.any(axis=1)))
            row = rows.start + int(np.argmax(over[k]))
            hits.append((k, Divergence(float(t[k]), names[row], float(steps[k, row]), rule)))
    return min(hits, key=lambda h: h[0]) if hits else None


def finish(loop, plant, fi, states, outputs, bending_notch=None):
    """A :class:`Flight` from one flight's arrays, cut at its first envelope violation.

    Parameters
    ----------
    loop : Loop
    plant : slosh.plant.Plant
    fi : FlightInputs
        Its inputs (times and true slosh frequency).
    states : ndarray, shape ``(n_s, N)``
    outputs : ndarray, shape ``(len(Loop.OUTPUTS), N)``
    bending_notch : ndarray, shape ``(N,)``, optional
        The bending notch as flown (:meth:`BendingTracking.notch`); default the
        loop's bending filter's schedule.

    Returns
    -------
    Flight
    """
    hit = envelope(states, loop, plant, fi.t)
    end = fi.t.size if hit is None else hit[0] + 1
    if bending_notch is None and loop.bending_filter is not None:
        bending_notch = loop.bending_filter.at(fi.t)[0]
    return Flight(case=loop.case, t=fi.t[:end], states=states[:, :end], outputs=outputs[:, :end],
                  slosh_frequency=fi.slosh_frequency[:, :end], loop=loop, divergence=None if hit is None else hit[1],
                  bending_notch=None if bending_notch is None else bending_notch[:end])


def numpy_flight(loop, plant, x0, inputs, progress=None, estimator=None, tracking=None):
    """One flight on the NumPy path: :func:`slosh.sim.loop.step` step after step, the reference of the compiled one.

    Parameters
    ----------
    loop : slosh.sim.loop.Loop
    plant : slosh.plant.Plant
    x0 : ndarray, shape ``(n_s,)``
        Initial loop state.
    inputs : ndarray, shape ``(n_in, N)``
        Per-step inputs (column ``k`` is step ``k``).
    progress : callable, optional
        Called with the fraction done every :data:`CHUNK` steps.
    estimator : Estimation, optional
        Scales the ``f_prior`` row every :data:`CHUNK` steps, as on the compiled path.
    tracking : BendingTracking, optional
        Sets the ``bend_f`` rows every :data:`CHUNK` steps, as on the compiled path.

    Returns
    -------
    states : ndarray, shape ``(n_s, N)``
        Loop state at the start of each step; NaN after a non-finite state.
    outputs : ndarray, shape ``(len(Loop.OUTPUTS), N)``
    """
    n = inputs.shape[1]
    states = np.full((x0.size, n), np.nan)
    outputs = np.full((len(Loop.OUTPUTS), n), np.nan)
    ops, state = numpy_ops(plant), x0
    factor, chunk = 1.0, None
    for k in range(n):
        if k % CHUNK == 0:  # the compiled path's chunks
            if estimator is not None:
                factor = estimator.scale(k, outputs.T[None])[0]
            if tracking is not None:
                chunk = inputs[:, k:k + CHUNK].T[None].copy()
                tracking.apply(k, outputs.T[None], chunk)
        column = inputs[:, k]
        if estimator is not None or tracking is not None:
            column = column.copy() if chunk is None else chunk[0, k % CHUNK]
            if estimator is not None:
                column[estimator.row] *= factor
        states[:, k] = state
        state, outputs[:, k] = step(loop, state, column, ops)
        if progress and k % CHUNK == 0:
            progress((k + 1) / n)
        if not np.all(np.isfinite(state)):
            break
    return states, outputs


def run_cases(schedule, scenario, cases, gains, config, backend="compiled", t_end=None, progress=None,
              placement=None, rng=None):
    """Fly several cases of one scenario, sharing their per-step inputs.

    On the compiled backend the cases that run the same step code (``rigid`` and
    ``pid``: the same loop, different inputs) fly as one batch through ``map``.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
    scenario : slosh.sim.scenario.Scenario
    cases : sequence of str
        Names from :data:`slosh.sim.loop.CASES`.
    gains : slosh.gnc.design.GainSchedule
    config : slosh.gnc.autopilot.LoopConfig
    backend : {"compiled", "numpy"}
    t_end : float, optional
        End time, s; the scenario's, else burnout.
    progress : callable, optional
        ``progress(case, fraction)``.
    placement : slosh.gnc.placement.Placement, optional
        The ``adaptive`` notch's shape (:func:`slosh.sim.loop.make_loop`); designed once here
        when omitted.
    rng : numpy.random.Generator, optional
        Of the sensor noise (:func:`slosh.sim.inputs.flight_inputs`).

    Returns
    -------
    dict
        ``{case: Flight}`` in the order of ``cases``.
    """
    if backend not in ("compiled", "numpy"):
        raise ValueError(f"backend = {backend!r}: must be 'compiled' or 'numpy'")
    if placement is None and any(case in PLACED for case in cases):  # one design for every placed case
        placement = scenario_placement(schedule, scenario, config, gains)
    bending_filter = scenario_bending_filter(schedule, scenario, config, gains, placement)
    loops = [make_loop(case, schedule, scenario, config, gains, placement, bending_filter) for case in cases]
    t_end = t_end or scenario.t_end or schedule.t_end
    shared = flight_inputs(schedule, scenario, loops[0], gains, t_end, rng) if loops else None
    # the cases share one bending filter: its tracker's tables are built once, and restarted for each batch
    tracking = bending_tracking(loops[:1], shared.t) if loops else None
    flights = {}
    if backend == "numpy":
        for loop in loops:
            fi = case_inputs(shared, loop)
            report = (lambda f, c=loop.case: progress(c, f)) if progress else None
            track = None if tracking is None else tracking.batch(1)
            states, outputs = numpy_flight(loop, loop.plant, initial_state(loop, schedule, scenario),
                                            fi.inputs, report, estimation([loop], fi.t), track)
            flights[loop.case] = finish(loop, loop.plant, fi, states, outputs,
                                        None if track is None else track.notch(fi.t.size)[0])
        return flights
    groups = {}  # cases that run the same step code fly as one batch
    for loop in loops:
        groups.setdefault(step_code(loop), []).append(loop)
    for code, members in groups.items():
        fis = [case_inputs(shared, loop) for loop in members]
        report = (lambda f, m=members: [progress(loop.case, f) for loop in m]) if progress else None
        track = None if tracking is None else tracking.batch(len(members))
        states, outputs = fly_chunks(compiled_flight(code, code.plant, len(members)),
                                     np.stack([initial_state(loop, schedule, scenario) for loop in members]),
                                     np.stack([fi.inputs.T for fi in fis]), report,
                                     estimator=estimation(members, shared.t), tracking=track)
        notch = None if track is None else track.notch(shared.t.size)
        for b, (loop, fi) in enumerate(zip(members, fis)):
            flights[loop.case] = finish(loop, loop.plant, fi, states[b].T, outputs[b].T,
                                        None if notch is None else notch[b])
    return {case: flights[case] for case in cases}


def run(schedule, scenario, case, gains, config, backend="compiled", t_end=None, progress=None, placement=None):
    """Fly one case.

    Parameters
    ----------
    schedule : slosh.vehicle.schedule.Schedule
    scenario : slosh.sim.scenario.Scenario
    case : str
        One of :data:`slosh.sim.loop.CASES`.
    gains : slosh.gnc.design.GainSchedule
    config : slosh.gnc.autopilot.LoopConfig
    backend : {"compiled", "numpy"}
    t_end : float, optional
        End time, s; the scenario's, else burnout.
    progress : callable, optional
        Called with the fraction done.
    placement : slosh.gnc.placement.Placement, optional
        The ``adaptive`` notch's shape, designed once per scenario like the
        gains (:func:`slosh.gnc.placement.design_placement`); designed here when
        omitted.

    Returns
    -------
    Flight
        Cut at the first envelope violation (``divergence`` then says where).
    """
    if case not in CASES:
        raise ValueError(f"case = {case!r}: must be one of {', '.join(CASES)}")
    report = (lambda _case, f: progress(f)) if progress else None
    return run_cases(schedule, scenario, [case], gains, config, backend, t_end, report, placement)[case]
