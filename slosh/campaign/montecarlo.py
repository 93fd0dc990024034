"""``python -m slosh montecarlo``: a dispersed campaign on Dask, written chunk by chunk.

The campaign file is a scenario with ``[dispersions]`` and ``[montecarlo]``
tables (:mod:`slosh.campaign.dispersion`). The client designs the nominal set-up
(:func:`slosh.campaign.batch.nominal`) while the Dask cluster starts and its
workers import the campaign code, then sends it to every worker. The runs are
cut into chunks of ``[montecarlo] chunk`` runs; each chunk is one Dask task that
flies its runs as one batch (:mod:`slosh.campaign.batch`). The client writes each finished chunk to
``<out>/chunk-<c>-<tag>.parquet`` (temporary file, then :func:`os.replace`) before it
counts it in the progress bar, so ``--resume`` continues from the chunk files
without redoing or duplicating a run. At the end it writes ``summary.md`` and
the figures (:func:`report`). See ``docs/montecarlo.md``.

Provenance: every chunk carries the campaign's digest (:func:`campaign_digest`:
the campaign file, its vehicle file, the seed and the code that makes the rows)
in its Parquet metadata and, as ``<tag>``, its first 16 hex digits in its name;
the folder's manifest (:mod:`slosh.campaign.folder`) lists every file the
campaign wrote there with its SHA-256. ``--resume`` uses only the chunks both
prove; any other chunk file is named on stderr, never counted and never touched.
"""

import hashlib
import json
import os
import re
import sys
from functools import cache
from pathlib import Path

from slosh.campaign.folder import begin, read_rows, survey, write_chunk, write_file
from slosh.errors import InputError, bounded_integer
from slosh.output import safe_name
from slosh.sim.scenario import MAX_SEED

__all__ = ["execute", "report", "replay", "add_parser", "main_montecarlo", "campaign_digest", "code_digest",
           "replay_command", "dask_setup", "cancel_race", "MAX_RUNS", "MAX_WORKERS", "SCHEDULER_TIMEOUT_S"]

#: Seconds ``--scheduler`` is given to answer.
SCHEDULER_TIMEOUT_S = 5

#: Largest ``--runs``.
MAX_RUNS = 1_000_000

#: Largest ``--workers``.
MAX_WORKERS = 256

_SCHEDULER = re.compile(r"(?P<scheme>tcp|tls|ws|wss)://(?P<host>[A-Za-z0-9._-]+|\[[0-9A-Fa-f:.]+\]):(?P<port>\d{1,5})")


@cache
def code_digest():
    """SHA-256 of the code that makes a campaign's rows.

    Every Python file of the ``slosh`` and ``slosh.generated`` packages (by
    relative path, then bytes), and the versions of Python and of the numerical
    libraries a flight goes through. Any change to them may change a row's bits,
    so a campaign folder of other code is another campaign.

    Returns
    -------
    str
        64 hex digits.
    """
    import platform

    import casadi
    import numpy
    import scipy

    import slosh
    import slosh.generated

    h = hashlib.sha256()
    for package in (slosh, slosh.generated):
        root = Path(package.__file__).parent
        for path in sorted(root.rglob("*.py")):
            h.update(f"{package.__name__}/{path.relative_to(root).as_posix()}\0".encode())
            h.update(path.read_bytes())
    versions = f"python {platform.python_version()} numpy {numpy.__version__} scipy {scipy.__version__} " \
               f"casadi {casadi.__version__}"
    h.update(versions.encode())
    return h.hexdigest()


def campaign_digest(campaign, seed):
    """The digest a campaign's chunks carry: what decides their rows.

    Parameters
    ----------
    campaign : slosh.campaign.dispersion.Campaign
        Its ``digest`` covers the campaign file's text and its vehicle file's.
    seed : int
        Campaign seed.

    Returns
    -------
    str
        SHA-256 hex of the campaign's ``digest``, the seed and :func:`code_digest`.
    """
    text = json.dumps({"inputs": campaign.digest, "seed": int(seed), "code": code_digest()}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def replay(scenario, seed, i):
    """Fly run ``i`` of a campaign alone, exactly as inside the campaign.

    Parameters
    ----------
    scenario : str or os.PathLike
        Campaign file, by name or path.
    seed : int or None
        Campaign seed; ``None`` for the file's default.
    i : int
        Run index.

    Returns
    -------
    slosh.sim.closed_loop.Flight
        With ``divergence`` set if the run diverged.

    Raises
    ------
    ValueError
        If the file is invalid (:class:`slosh.vehicle.definition.InputError`) or the
        run's draw is not physical.
    """
    from slosh.campaign.batch import fly, nominal, run_inputs, true_frequency
    from slosh.campaign.dispersion import load_campaign

    i = bounded_integer("replay", "i", i, 0, MAX_SEED)
    seed = None if seed is None else bounded_integer("replay", "seed", seed, 0, MAX_SEED)
    campaign = load_campaign(scenario)
    nom = nominal(campaign)
    _, inputs, grid_params = run_inputs(nom, campaign.seed if seed is None else seed, i)
    return fly(nom, [inputs], true_frequency(nom, [grid_params]))[0]


def replay_command(label, seed, default_seed, i):
    """The command line that replays run ``i``.

    Parameters
    ----------
    label : str
        The campaign file as the user named it.
    seed, default_seed : int
        The campaign's seed and the file's default (``--mc-seed`` only if they differ).
    i : int
        Run index.

    Returns
    -------
    str
    """
    extra = "" if seed == default_seed else f" --mc-seed {seed}"
    return f"python -m slosh sim --scenario {label} --mc-run {i}{extra}"


def _named(names, most=3):
    return ", ".join(names[:most]) + (f" and {len(names) - most} more" if len(names) > most else "")


def _task(nom, seed, chunk, runs):
    """The Dask task of one chunk: the worker's code digest (it must be the client's) and the chunk's rows."""
    from slosh.campaign.batch import run_chunk

    return code_digest(), run_chunk(nom, seed, chunk, runs)


def execute(campaign, runs, out, seed=None, workers=1, scheduler=None, resume=False, progress=True):
    """Fly a campaign on Dask and write its chunk files and report.

    Parameters
    ----------
    campaign : slosh.campaign.dispersion.Campaign
    runs : int
        Number of runs, indices ``0 .. runs - 1``.
    out : str or os.PathLike
        Results folder.
    seed : int, optional
        Campaign seed; the file's default if omitted.
    workers : int
        Worker processes of the embedded ``LocalCluster`` (one thread each).
    scheduler : str, optional
        Address of an existing Dask scheduler to use instead, ``tcp://HOST:PORT``
        (or ``tls``, ``ws``, ``wss``); it must answer within
        :data:`SCHEDULER_TIMEOUT_S`, and its workers must run the same code.
    resume : bool
        Continue the campaign in ``out``: fly only chunks with missing runs.
    progress : bool
        Show a progress bar on stderr.

    Returns
    -------
    dict
        ``runs``, ``failed``, ``passed`` (counts over all runs in ``out``),
        ``flown`` (runs flown by this call) and ``ignored`` (the chunk files of
        other campaigns in ``out``, named on stderr and never counted).

    Raises
    ------
    slosh.errors.InputError
        If an argument is out of range, ``out`` may not be written, holds another
        campaign, holds one and ``resume`` is false, holds a file at a chunk name
        this campaign needs, or a chunk file of this campaign fails its checks
        (the message names the file to delete); a dispersion that can draw a
        value its parameter forbids (:func:`slosh.campaign.dispersion.check_draws`);
        a scheduler that is malformed or does not answer. All before anything
        is flown or written.
    """
    from concurrent.futures import ThreadPoolExecutor

    from distributed import as_completed
    from threadpoolctl import threadpool_limits
    from tqdm import tqdm

    from slosh.campaign.batch import chunk_runs, nominal

    runs = bounded_integer("execute", "runs", runs, 1, MAX_RUNS)
    workers = bounded_integer("execute", "workers", workers, 1, MAX_WORKERS)
    seed = campaign.seed if seed is None else bounded_integer("execute", "seed", seed, 0, MAX_SEED)
    if scheduler is not None:
        _check_scheduler(scheduler)
    else:
        _check_memory(campaign, workers)
    key = campaign_digest(campaign, seed)
    path, new, done, blocked, ignored = survey(out, campaign, seed, key, resume)
    size = campaign.chunk
    todo = [c for c in range(-(-runs // size)) if not set(chunk_runs(c, size, runs)) <= done]
    for c in todo:
        if c in blocked:
            raise InputError(str(path / blocked[c]), "file", blocked[c],
                             f"holds the name of this campaign's chunk {c}, but the campaign did not write it here: "
                             "move it away and --resume flies its runs")
    if ignored:
        print(f"{out}: ignoring {len(ignored)} chunk file(s) that this campaign did not write (never counted): "
              f"{_named(ignored)}", file=sys.stderr)
    already = sum(1 for i in done if i < runs)
    flown = 0
    with ThreadPoolExecutor(1) as pool:  # starts and stops the cluster while the client computes
        if todo:
            # an external scheduler answers (or not) before the set-up; a new cluster starts beside it
            starting = None if scheduler is not None else pool.submit(_connect, None, workers)
            client, cluster = _connect(scheduler, workers) if scheduler is not None else (None, None)
            try:
                with threadpool_limits(1):  # one BLAS thread, as in Dask's workers
                    nom = nominal(campaign)
                if new:
                    begin(path, campaign, seed, key)
            except BaseException:
                _close(*(starting.result() if starting else (client, cluster)))
                raise
            if starting:
                client, cluster = starting.result()
            bar = tqdm(total=runs, initial=already, unit="run", file=sys.stderr, disable=not progress,
                       desc="montecarlo", dynamic_ncols=True)
            try:
                nom = client.scatter(nom, broadcast=True, hash=False)
                # lowest chunks first, so that an interrupted campaign leaves the first runs done
                futures = [client.submit(_task, nom, seed, c, runs, pure=False, priority=-c) for c in todo]
                failed = 0
                for future in as_completed(futures):
                    code, rows = future.result()
                    if code != code_digest():
                        raise InputError("execute", "scheduler", scheduler,
                                         f"a worker runs other slosh code (digest {code[:12]}, this client's "
                                         f"{code_digest()[:12]}): give the workers the same slosh")
                    chunk = rows[0]["chunk"]
                    new_rows = [r for r in rows if r["run"] not in done]
                    write_chunk(path, chunk, rows, key)
                    failed += sum(r["failed"] for r in new_rows)
                    flown += len(new_rows)
                    bar.set_postfix(failed=failed, refresh=False)
                    bar.update(len(new_rows))
                    future.release()
            finally:
                bar.close()
                closing = pool.submit(_close, client, cluster)  # the cluster shuts down while the report is drawn
        rows = report(path, campaign, seed, runs)
        if todo:
            closing.result()
    keep = rows["run"] < runs
    return {"runs": int(keep.sum()), "failed": int(rows["failed"][keep].sum()),
            "passed": int(rows["passed"][keep].sum()), "flown": flown, "ignored": ignored}


def _check_scheduler(scheduler, source="execute", field="scheduler"):
    """Refuse a scheduler address that is not ``SCHEME://HOST:PORT``, at once."""
    match = _SCHEDULER.fullmatch(scheduler) if isinstance(scheduler, str) else None
    if match is None or not 1 <= int(match["port"]) <= 65535:
        raise InputError(source, field, scheduler, "must be a Dask scheduler address, tcp://HOST:PORT (or tls, ws, "
                                                   "wss), port 1 .. 65535")


def cancel_race(record):
    """Whether a log record is the traceback of Dask's ``sync`` cancelling a future it has not made yet.

    Ctrl-C while the client waits in ``distributed.utils.sync`` schedules its
    ``cancel`` callback; when the interrupt comes before the coroutine has
    created its future, that callback raises ``NameError`` (distributed
    2026.11) and tornado logs its traceback. There was nothing to cancel, so the
    campaign drops that one record and keeps Ctrl-C to its one line.

    Parameters
    ----------
    record : logging.LogRecord

    Returns
    -------
    bool
    """
    import traceback

    if not record.exc_info or not isinstance(record.exc_info[1], NameError):
        return False
    last = traceback.extract_tb(record.exc_info[2])[-1]
    return last.name == "cancel" and Path(last.filename).parts[-2:] == ("distributed", "utils.py")


def _not_cancel_race(record):
    return not cancel_race(record)


def _connect(scheduler, workers):
    """The Dask client of ``scheduler``, or of a new ``LocalCluster`` of ``workers`` processes; and that cluster."""
    import logging

    import dask
    from distributed import Client, LocalCluster

    tornado = logging.getLogger("tornado.application")
    if _not_cancel_race not in tornado.filters:
        tornado.addFilter(_not_cancel_race)
    if scheduler is not None:
        try:
            return Client(scheduler, timeout=SCHEDULER_TIMEOUT_S), None
        except (OSError, ValueError) as error:  # a timeout is an OSError
            raise InputError("execute", "scheduler", scheduler,
                             f"no Dask scheduler answered there within {SCHEDULER_TIMEOUT_S} s "
                             f"({type(error).__name__})") from None
    # Dask's nanny gives its workers MALLOC_TRIM_THRESHOLD_ = 65536, which fixes glibc's mmap threshold: each
    # large temporary of a chunk is then mapped and unmapped anew, and a chunk takes about a third longer
    # (docs/montecarlo.md); a worker's memory is bounded by its chunk, so it keeps glibc's own thresholds
    with dask.config.set({"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}):
        # each worker imports the campaign code as it starts, not on its first task, and leaves Ctrl-C to the client
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.ERROR, preload=["slosh.campaign.batch", "slosh.campaign.montecarlo"])
    return Client(cluster), cluster


def dask_setup(worker):
    """Dask's hook of a preloaded module, run in each worker of the embedded cluster as it starts.

    A terminal's Ctrl-C reaches every process of its group: the workers ignore
    it, so that the client alone reports the interruption (one line) and shuts
    them down.

    Parameters
    ----------
    worker : distributed.Worker

    Returns
    -------
    None
    """
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _close(client, cluster):
    if client is not None:
        client.close()
    if cluster is not None:
        cluster.close()


def _check_memory(campaign, workers):
    """Refuse a campaign whose chunks, flown ``workers`` at a time, need more than half the memory."""
    from slosh.sim import scenario as sc

    per_run = sc.flight_bytes(campaign.scenario.vehicle, sc.flight_steps(campaign.scenario)) / 4  # one case
    need, memory = workers * campaign.chunk * per_run, sc.machine_memory()
    if need > memory / 2:
        raise InputError("command line", "--workers", workers,
                         f"{workers} chunks of {campaign.chunk} runs at once need about {need / 1e9:.3g} GB: more "
                         f"than half this machine's {memory / 1e9:.3g} GB; lower --workers or [montecarlo] chunk")


def _stats(values):
    import numpy as np

    v = values[np.isfinite(values)]
    if v.size == 0:
        return None
    mean, sigma = float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else 0.0
    return {"n": v.size, "mean": mean, "sigma": sigma, "p1": float(np.percentile(v, 1)),
            "p99": float(np.percentile(v, 99)), "3sigma": 3 * sigma}


def _figure(shape, size):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    return fig, fig.subplots(*shape, squeeze=False)


def _estimate_lines(rows, ok):
    """The estimate's convergence share and error, and the slosh energy, as report lines."""
    import numpy as np

    def stat(name, reduce, scale=1.0, digits=1):
        # "n/a" where no run measured it (every flight shorter than 20 s), instead of an all-NaN warning
        v = rows[name][ok]
        v = v[np.isfinite(v)]
        return f"{scale * reduce(v):.{digits}f}" if v.size else "n/a"

    conv = np.isfinite(rows["convergence_time_s"]) & ok
    if not np.isfinite(rows["frequency_error_pct"]).any():
        return []
    visible = np.isfinite(rows["first_visible_s"]) & ok
    # the gate is the paper case's recursive estimator's; the other cases have none
    gate = (f"the estimator's gate open {stat('gate_open_share', np.median, 100)} % of the flight in the median run "
            f"({stat('gate_open_share', np.max, 100)} % at most); " if np.isfinite(rows["gate_open_share"][ok]).any()
            else "")
    return [f"Frequency estimate converged (within 3 % for 5 s after the first excitation) in {int(conv.sum())} of "
            f"{ok.size} runs; median error after convergence {stat('frequency_error_pct', np.median, digits=2)} %; "
            f"median share within 10 % of a mode after 20 s {stat('within_10pct_after_20s', np.median, 100)} %; {gate}"
            f"a slosh line visible in {int(visible.sum())} runs, and in those the estimate within 5 % of a true "
            f"pole from then on {stat('within_5pct_once_visible', np.median, 100)} % of the time in the median run. "
            f"Slosh energy: median {stat('slosh_energy_db', np.median, digits=2)} dB re 1 J.", ""]


def report(out, campaign, seed, runs):
    """Write ``summary.md``, ``histograms.png`` and ``scatter.png`` of the runs ``0 .. runs - 1`` in ``out``.

    Statistics per metric over the runs that did not fail: mean, sigma, 1st and
    99th percentiles, 3 sigma and, where ``[montecarlo]`` sets a limit, the pass
    rate; then the worst runs of each limited metric and the failed runs, each
    with its replay command.

    Parameters
    ----------
    out : str or os.PathLike
        Campaign folder.
    campaign : slosh.campaign.dispersion.Campaign
    seed : int
        Campaign seed.
    runs : int
        Runs ``0 .. runs - 1`` are reported.

    Returns
    -------
    dict of str to numpy.ndarray
        The rows of the folder (:func:`slosh.campaign.folder.read_rows`), all runs.
    """
    import numpy as np

    from slosh.campaign.batch import campaign_metrics
    from slosh.campaign.dispersion import LIMITS

    out = Path(out)
    every = read_rows(out)
    keep = every["run"] < runs
    rows = {k: v[keep] for k, v in every.items()}
    ok = ~rows["failed"]
    limit_of = {LIMITS[key][0]: (key, value, LIMITS[key][1]) for key, value in campaign.limits.items()}
    names = [d.name for d in campaign.dispersions]
    lines = [f"# Monte Carlo: {campaign.label}", "",
             f"{rows['run'].size} runs (seed {seed}, case {campaign.case}, chunks of {campaign.chunk}); "
             f"{int((~ok).sum())} failed; {int(rows['passed'].sum())} passed every limit "
             f"({100 * rows['passed'].mean():.1f} %).", "",
             *_estimate_lines(rows, ok),
             "Statistics over the runs that did not fail. Pass rate: share of all runs within the limit.", "",
             "| metric | n | mean | sigma | 1 % | 99 % | 3 sigma | limit | pass rate |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    metrics = campaign_metrics(campaign)
    for metric in metrics:
        s = _stats(rows[metric][ok])
        limit = limit_of.get(metric)
        if limit:
            key, value, sense = limit
            v = rows[metric]
            within = (v <= value) if sense == "max" else (v >= value)
            rate = f"{100 * np.mean(within & ok):.1f} %"
            lim = f"{'<=' if sense == 'max' else '>='} {value:g}"
        else:
            rate = lim = "-"
        if s is None:
            lines.append(f"| {metric} | 0 | - | - | - | - | - | {lim} | {rate} |")
        else:
            lines.append(f"| {metric} | {s['n']} | {s['mean']:.4g} | {s['sigma']:.4g} | {s['p1']:.4g} | "
                         f"{s['p99']:.4g} | {s['3sigma']:.4g} | {lim} | {rate} |")
    lines += ["", "## Dispersed inputs", "", "| parameter | mean | sigma | min | max |",
              "| --- | --- | --- | --- | --- |"]
    for name in names:
        v = rows[name].astype(float)
        lines.append(f"| {name} | {v.mean():.4g} | {v.std():.4g} | {v.min():.4g} | {v.max():.4g} |")
    lines += ["", "## Worst cases", ""]
    for metric, (key, value, sense) in limit_of.items():
        v = np.where(ok, rows[metric], np.nan)
        order = np.argsort(-v if sense == "max" else v)
        worst = [int(k) for k in order if np.isfinite(v[k])][:5]
        lines += [f"{metric} (limit {key} = {value:g}):", ""]
        lines += [f"- run {rows['run'][k]}: {rows[metric][k]:.4g}; `"
                  f"{replay_command(campaign.label, seed, campaign.seed, rows['run'][k])}`" for k in worst]
        lines.append("")
    failed = np.flatnonzero(~ok)
    lines += [f"Failed runs ({failed.size}):", ""]
    lines += [f"- run {rows['run'][k]}: {rows['error'][k]}; "
              f"`{replay_command(campaign.label, seed, campaign.seed, rows['run'][k])}`" for k in failed[:20]]
    if failed.size > 20:
        lines.append(f"- ... and {failed.size - 20} more (see the chunk files)")
    lines += ["", "Figures: `histograms.png` (metrics), `scatter.png` (metrics against the dispersed inputs; "
              "failed runs in red).", ""]
    _histograms(out, rows, ok, limit_of, metrics)
    _scatter(out, rows, ok, names, limit_of)
    write_file(out, "summary.md", lambda tmp: tmp.write_text("\n".join(lines), encoding="utf-8"))
    return every


def _save(fig, out, name, left, bottom, top, wspace, hspace):
    """Write ``fig`` as ``out/name`` with fixed margins (inches; a tight layout costs more than the drawing)."""
    width, height = fig.get_size_inches()
    fig.subplots_adjust(left=left / width, bottom=bottom / height, right=1 - 0.15 / width, top=1 - top / height,
                        wspace=wspace, hspace=hspace)
    write_file(out, name, lambda tmp: fig.savefig(tmp, dpi=90, format="png"))


def _histograms(out, rows, ok, limit_of, metrics):
    import numpy as np

    lines = -(-len(metrics) // 4)  # four a line, every metric drawn
    fig, axes = _figure((lines, 4), (15, 3.15 * lines))
    for ax in axes.flat[len(metrics):]:
        ax.set_visible(False)
    for ax, metric in zip(axes.flat, metrics):
        v = rows[metric][ok]
        v = v[np.isfinite(v)]
        if v.size:
            ax.hist(v, bins=max(5, min(40, v.size // 3)), color="C0")
        if metric in limit_of:
            ax.axvline(limit_of[metric][1], color="C3", ls="--", label="limit")
            ax.legend()
        ax.set(title=metric, ylabel="runs")
    _save(fig, out, "histograms.png", left=0.7, bottom=0.4, top=0.35, wspace=0.3, hspace=0.35)


def _scatter(out, rows, ok, names, limit_of):
    from matplotlib.ticker import NullLocator

    from slosh.campaign.batch import BENDING_METRICS

    metrics = ["max_delta_deg", "max_slosh_m", "delta_band_reduction_db", "frequency_error_pct",
               *(m for m in BENDING_METRICS if m in rows)]
    if not names:
        return
    fig, axes = _figure((len(metrics), len(names)), (2.4 * len(names) + 1, 2.2 * len(metrics) + 0.5))
    for r, metric in enumerate(metrics):
        for c, name in enumerate(names):
            ax = axes[r, c]
            x = rows[name].astype(float)
            ax.plot(x[ok], rows[metric][ok], ".", ms=3, color="C0")
            ax.plot(x[~ok], rows[metric][~ok], "x", ms=4, color="C3")
            if metric in limit_of:
                ax.axhline(limit_of[metric][1], color="C3", ls="--", lw=0.8)
            # a row plots one metric, a column one input: their ranges are the same along it, so only
            # the outer axes carry ticks (the inner ones would cost most of the drawing)
            if r == len(metrics) - 1:
                ax.set_xlabel(name)
            else:
                ax.xaxis.set_major_locator(NullLocator())
            if c == 0:
                ax.set_ylabel(metric)
            else:
                ax.yaxis.set_major_locator(NullLocator())
    _save(fig, out, "scatter.png", left=0.8, bottom=0.55, top=0.1, wspace=0.06, hspace=0.06)


def add_parser(subparsers):
    """Add the ``montecarlo`` subcommand to an ``argparse`` subparsers object.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        From ``ArgumentParser.add_subparsers``.

    Returns
    -------
    argparse.ArgumentParser
        The subcommand's parser.
    """
    p = subparsers.add_parser("montecarlo", help="dispersed Monte Carlo campaign of a scenario on Dask",
                              description="Fly --runs dispersed runs of a campaign file (a scenario with "
                                          "[dispersions] and [montecarlo] tables) and write one Parquet file per "
                                          "chunk, summary.md and figures.")
    p.add_argument("--scenario", required=True, metavar="NAME|FILE", help="campaign file, by name or path")
    p.add_argument("--runs", type=int, required=True, metavar="N")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1, metavar="K",
                   help="worker processes of the embedded cluster (default: the CPU count)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="use an existing Dask scheduler instead; its results are unpickled, so give only a "
                        "scheduler you trust")
    p.add_argument("--out", metavar="DIR", help="results folder (default results/<scenario>-mc)")
    p.add_argument("--resume", action="store_true", help="continue the campaign in --out")
    p.add_argument("--seed", type=int, metavar="S", help="campaign seed (default [montecarlo] seed, else the "
                                                         "scenario's)")
    return p


def main_montecarlo(args):
    """Run the ``montecarlo`` subcommand.

    Parameters
    ----------
    args : argparse.Namespace
        From the parser of :func:`add_parser`.

    Returns
    -------
    int
        Exit status 0.

    Raises
    ------
    slosh.errors.InputError
        On invalid input (nothing flown): the arguments :func:`execute` refuses
        are named as the command line's options.
    """
    from slosh.campaign.dispersion import load_campaign

    for name, low, high in (("runs", 1, MAX_RUNS), ("workers", 1, MAX_WORKERS), ("seed", 0, MAX_SEED)):
        if getattr(args, name) is not None:
            bounded_integer("command line", f"--{name}", getattr(args, name), low, high)
    if args.scheduler is not None:
        _check_scheduler(args.scheduler, "command line", "--scheduler")
    campaign = load_campaign(args.scenario)
    out = args.out if args.out is not None else f"results/{safe_name(campaign.scenario.name)}-mc"
    try:
        result = execute(campaign, args.runs, out, seed=args.seed, workers=args.workers, scheduler=args.scheduler,
                         resume=args.resume)
    except InputError as error:
        if error.source != "execute":
            raise
        raise InputError("command line", f"--{error.field}", error.value, error.rule) from None
    print(f"wrote {out}/: {result['runs']} runs ({result['flown']} flown now), {result['failed']} failed, "
          f"{result['passed']} passed; summary.md")
    return 0
