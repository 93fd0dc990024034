"""``python -m slosh montecarlo``: a dispersed campaign on Dask, written chunk by chunk.

The campaign file is a scenario with ``[dispersions]`` and ``[montecarlo]``
tables (:mod:`slosh.campaign.dispersion`). The client designs the nominal set-up
(:func:`slosh.campaign.batch.nominal`) while the Dask cluster starts and its
workers import the campaign code, then sends it to every worker. The runs are
cut into chunks of ``[montecarlo] chunk`` runs; each chunk is one Dask task that
flies its runs as one batch (:mod:`slosh.campaign.batch`). The client writes each finished chunk to
``<out>/chunk-<c>.parquet`` (temporary file, then :func:`os.replace`) before it
counts it in the progress bar, so ``--resume`` continues from the chunk files
without redoing or duplicating a run. At the end it writes ``summary.md`` and
the figures (:func:`report`). See ``docs/montecarlo.md``.
"""

import json
import os
import re
import sys
from pathlib import Path

from slosh.errors import InputError, bounded_integer
from slosh.output import Marker, alive, check_folder, safe_name
from slosh.sim.scenario import MAX_SEED

__all__ = ["execute", "read_rows", "report", "replay", "add_parser", "main_montecarlo",
           "replay_command", "MARKER", "MAX_RUNS", "MAX_WORKERS"]

_META = "campaign.json"

#: A campaign folder is slosh's own when its ``campaign.json`` holds the campaign's digest.
MARKER = Marker(_META, '"digest"')

#: Largest ``--runs``.
MAX_RUNS = 1_000_000

#: Largest ``--workers``.
MAX_WORKERS = 256

_CHUNK = re.compile(r"chunk-(\d{5,})\.parquet")
_TEMPORARY = re.compile(r"\..+\.(\d+)\.tmp(?:\.\w+)?")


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


def _chunk_path(out, chunk):
    return Path(out) / f"chunk-{chunk:05d}.parquet"


def _chunk_files(out):
    """The chunk files of a folder as ``{chunk: path}``; a stray ``chunk-*`` name is an InputError."""
    files = {}
    for path in sorted(Path(out).glob("chunk-*")):
        match = _CHUNK.fullmatch(path.name)
        if not match or not path.is_file():
            raise InputError(str(path), "file", path.name, "is not a chunk file slosh wrote (chunk-NNNNN.parquet): "
                                                           "delete or move it")
        files[int(match[1])] = path
    return files


def read_rows(out):
    """All rows of a campaign folder, as ``{column: numpy array}`` sorted by run (empty dict if none).

    Parameters
    ----------
    out : str or os.PathLike
        Campaign folder.

    Returns
    -------
    dict of str to numpy.ndarray
        One array per column, each of shape ``(runs,)``.

    Raises
    ------
    slosh.errors.InputError
        If a chunk file cannot be read, naming the file to delete.
    """
    import numpy as np
    import pyarrow as pa

    files = _chunk_files(out)
    if not files:
        return {}
    table = pa.concat_tables([_read_chunk(path) for path in files.values()], promote_options="default")
    order = np.argsort(table.column("run").to_numpy(), kind="stable")
    return {name: np.asarray(table.column(name).to_numpy(zero_copy_only=False))[order] for name in table.column_names}


def _read_chunk(path):
    import pyarrow.parquet as pq

    try:
        return pq.read_table(path)
    except Exception as error:  # pyarrow raises several types for a damaged file
        raise InputError(str(path), "file", path.name, f"is not a readable chunk ({type(error).__name__}): "
                                                       "delete it and --resume flies its runs again") from None


def _check_chunks(out, campaign, seed):
    """Validate every chunk file of ``out`` against the campaign; returns the finished runs.

    Each file must hold exactly the columns this campaign writes, the seed, its
    own chunk number and runs inside its chunk's range, each once; so no run
    can be counted twice.
    """
    from slosh.campaign.batch import METRICS

    columns = {"run", "seed", "chunk", "failed", "passed", "error", *METRICS, *(d.name for d in campaign.dispersions)}
    size, done = campaign.chunk, set()
    for chunk, path in _chunk_files(out).items():
        table = _read_chunk(path)
        delete = f"delete {path} and --resume flies its runs again"
        if set(table.column_names) != columns:
            odd = sorted(set(table.column_names) ^ columns)
            raise InputError(str(path), "columns", odd[:3], f"not this campaign's schema: {delete}")
        runs = [int(i) for i in table.column("run").to_pylist()]
        for name, want in (("chunk", chunk), ("seed", seed)):
            values = set(table.column(name).to_pylist())
            if values != {want}:
                raise InputError(str(path), name, sorted(values - {want})[:3] or None,
                                 f"must be {want} in every row: {delete}")
        bad = [i for i in runs if not chunk * size <= i < (chunk + 1) * size]
        if bad:
            raise InputError(str(path), "run", bad[0], f"must lie in chunk {chunk}'s runs {chunk * size} .. "
                                                       f"{(chunk + 1) * size - 1}: {delete}")
        if len(set(runs)) != len(runs):
            twice = next(i for i in runs if runs.count(i) > 1)
            raise InputError(str(path), "run", twice, f"appears twice: {delete}")
        done.update(runs)
    return done


def _write_chunk(out, chunk, rows):
    import pyarrow as pa
    import pyarrow.parquet as pq

    columns = {key: [row[key] for row in rows] for key in rows[0]}
    table = pa.table({key: pa.array(values, type=pa.string() if key == "error" else None)
                      for key, values in columns.items()})
    path = _chunk_path(out, chunk)
    tmp = _temporary(path)
    pq.write_table(table, tmp)
    os.replace(tmp, path)


def _temporary(path):
    """The temporary name of ``path`` while it is written: ``.<name>.<pid>.tmp<suffix>``."""
    return path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")


def _clean_temporaries(out):
    """Remove the temporary files that killed processes left in the campaign folder."""
    for path in Path(out).glob(".*.tmp*"):
        match = _TEMPORARY.fullmatch(path.name)
        if match and path.is_file() and not alive(int(match[1])):
            path.unlink()


def _prepare(out, campaign, seed, resume):
    """Create or check the folder by the write rule; returns the set of finished runs.

    Raises
    ------
    slosh.errors.InputError
        If ``out`` may not be written (:func:`slosh.output.check_folder`), holds
        a campaign and ``resume`` is false, holds another campaign, or a chunk
        file is not this campaign's.
    """
    given, out = str(out), check_folder(out, MARKER)
    meta = {"scenario": campaign.label, "digest": campaign.digest, "seed": seed, "chunk": campaign.chunk,
            "case": campaign.case}
    meta_path = out / _META
    if meta_path.exists():
        if not resume:
            raise InputError("command line", "--out", given,
                             "holds a campaign: pass --resume to continue it, or choose another --out")
        try:
            old = json.loads(meta_path.read_text(encoding="utf-8"))
            if not isinstance(old, dict):
                raise ValueError("not an object")
        except (ValueError, OSError) as error:
            raise InputError(str(meta_path), "file", _META, f"is not a campaign record ({type(error).__name__}): "
                                                            "delete the folder or choose another --out") from None
        for key in ("digest", "seed", "chunk"):
            if old.get(key) != meta[key]:
                raise InputError(str(meta_path), key, old.get(key), f"is {meta[key]!r} now: not the same campaign; "
                                                                    "choose another --out")
        _clean_temporaries(out)
        return _check_chunks(out, campaign, seed)
    out.mkdir(parents=True, exist_ok=True)
    tmp = _temporary(meta_path)
    tmp.write_text(json.dumps(meta, indent=2) + "\n")
    os.replace(tmp, meta_path)
    return set()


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
        Address of an existing Dask scheduler to use instead.
    resume : bool
        Continue the campaign in ``out``: fly only chunks with missing runs.
    progress : bool
        Show a progress bar on stderr.

    Returns
    -------
    dict
        ``runs``, ``failed``, ``passed`` (counts over all runs in ``out``) and
        ``flown`` (runs flown by this call).

    Raises
    ------
    slosh.errors.InputError
        If an argument is out of range, ``out`` may not be written, holds another
        campaign, holds one and ``resume`` is false, or holds a chunk file that
        is not this campaign's (the message names the file to delete). All
        before anything is flown.
    """
    from concurrent.futures import ThreadPoolExecutor

    from distributed import as_completed
    from threadpoolctl import threadpool_limits
    from tqdm import tqdm

    from slosh.campaign.batch import chunk_runs, nominal, run_chunk

    runs = bounded_integer("execute", "runs", runs, 1, MAX_RUNS)
    workers = bounded_integer("execute", "workers", workers, 1, MAX_WORKERS)
    seed = campaign.seed if seed is None else bounded_integer("execute", "seed", seed, 0, MAX_SEED)
    if not scheduler:
        _check_memory(campaign, workers)
    done = _prepare(out, campaign, seed, resume)
    size = campaign.chunk
    todo = [c for c in range(-(-runs // size)) if not set(chunk_runs(c, size, runs)) <= done]
    already = sum(1 for i in done if i < runs)
    flown = 0
    with ThreadPoolExecutor(1) as pool:  # starts and stops the cluster while the client computes
        if todo:
            starting = pool.submit(_connect, scheduler, workers)
            try:
                with threadpool_limits(1):  # one BLAS thread, as in Dask's workers
                    nom = nominal(campaign)
            except BaseException:
                _close(*starting.result())
                raise
            client, cluster = starting.result()
            bar = tqdm(total=runs, initial=already, unit="run", file=sys.stderr, disable=not progress,
                       desc="montecarlo", dynamic_ncols=True)
            try:
                nom = client.scatter(nom, broadcast=True, hash=False)
                # lowest chunks first, so that an interrupted campaign leaves the first runs done
                futures = [client.submit(run_chunk, nom, seed, c, runs, pure=False, priority=-c) for c in todo]
                failed = 0
                for future in as_completed(futures):
                    rows = future.result()
                    chunk = rows[0]["chunk"]
                    new = [r for r in rows if r["run"] not in done]
                    _write_chunk(out, chunk, rows)
                    failed += sum(r["failed"] for r in new)
                    flown += len(new)
                    bar.set_postfix(failed=failed, refresh=False)
                    bar.update(len(new))
                    future.release()
            finally:
                bar.close()
                closing = pool.submit(_close, client, cluster)  # the cluster shuts down while the report is drawn
        rows = report(out, campaign, seed, runs)
        if todo:
            closing.result()
    keep = rows["run"] < runs
    return {"runs": int(keep.sum()), "failed": int(rows["failed"][keep].sum()),
            "passed": int(rows["passed"][keep].sum()), "flown": flown}


def _connect(scheduler, workers):
    """The Dask client of ``scheduler``, or of a new ``LocalCluster`` of ``workers`` processes; and that cluster."""
    import logging

    from distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler), None
    # each worker imports the campaign code as it starts, not on its first task
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.ERROR, preload=["slosh.campaign.batch"])
    return Client(cluster), cluster


def _close(client, cluster):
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
    return [f"Frequency estimate converged (within 3 % for 5 s after the first excitation) in {int(conv.sum())} of "
            f"{ok.size} runs; median error after convergence {stat('frequency_error_pct', np.median, digits=2)} %; "
            f"median share within 10 % of a mode after 20 s {stat('within_10pct_after_20s', np.median, 100)} %; "
            f"the estimator's gate open {stat('gate_open_share', np.median, 100)} % of the flight in the median run "
            f"({stat('gate_open_share', np.max, 100)} % at most). "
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
        The rows of the folder (:func:`read_rows`), all runs.
    """
    import numpy as np

    from slosh.campaign.batch import METRICS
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
    for metric in METRICS:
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
    _histograms(out / "histograms.png", rows, ok, limit_of)
    _scatter(out / "scatter.png", rows, ok, names, limit_of)
    path = out / "summary.md"
    tmp = _temporary(path)
    tmp.write_text("\n".join(lines))
    os.replace(tmp, path)
    return every


def _save(fig, path, left, bottom, top, wspace, hspace):
    """Write ``fig`` with fixed margins (inches; a tight layout costs more than the drawing)."""
    width, height = fig.get_size_inches()
    fig.subplots_adjust(left=left / width, bottom=bottom / height, right=1 - 0.15 / width, top=1 - top / height,
                        wspace=wspace, hspace=hspace)
    tmp = _temporary(path)
    fig.savefig(tmp, dpi=90)
    os.replace(tmp, path)


def _histograms(path, rows, ok, limit_of):
    import numpy as np

    from slosh.campaign.batch import METRICS

    fig, axes = _figure((3, 4), (15, 9.5))
    for ax in axes.flat[len(METRICS):]:
        ax.set_visible(False)
    for ax, metric in zip(axes.flat, METRICS):
        v = rows[metric][ok]
        v = v[np.isfinite(v)]
        if v.size:
            ax.hist(v, bins=max(5, min(40, v.size // 3)), color="C0")
        if metric in limit_of:
            ax.axvline(limit_of[metric][1], color="C3", ls="--", label="limit")
            ax.legend()
        ax.set(title=metric, ylabel="runs")
    _save(fig, path, left=0.7, bottom=0.4, top=0.35, wspace=0.3, hspace=0.35)


def _scatter(path, rows, ok, names, limit_of):
    from matplotlib.ticker import NullLocator

    metrics = ["max_delta_deg", "max_slosh_m", "delta_band_reduction_db", "frequency_error_pct"]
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
    _save(fig, path, left=0.8, bottom=0.55, top=0.1, wspace=0.06, hspace=0.06)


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
        Exit status: 0, or 2 on invalid input (one line on stderr, nothing flown).
    """
    from slosh.campaign.dispersion import load_campaign

    try:
        for name, low, high in (("runs", 1, MAX_RUNS), ("workers", 1, MAX_WORKERS), ("seed", 0, MAX_SEED)):
            if getattr(args, name) is not None:
                bounded_integer("command line", f"--{name}", getattr(args, name), low, high)
        campaign = load_campaign(args.scenario)
        out = args.out or f"results/{safe_name(campaign.scenario.name)}-mc"
        result = execute(campaign, args.runs, out, seed=args.seed, workers=args.workers, scheduler=args.scheduler,
                         resume=args.resume)
    except InputError as error:
        print(error, file=sys.stderr)
        return 2
    print(f"wrote {out}/: {result['runs']} runs ({result['flown']} flown now), {result['failed']} failed, "
          f"{result['passed']} passed; summary.md")
    return 0
