"""A campaign's table (CSV appended row by row, Parquet rewritten from it), its summary and plots.

``runs.csv`` is the journal: each finished run is appended (and flushed) as it comes, so a killed
campaign keeps every finished row and a rerun knows which runs are done (their ``key``).
``runs.parquet`` holds the same rows (pyarrow), rewritten atomically as rows come.  No rclpy here.
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from uv_sim.tools.campaign_run import STATUS_OK, STATUS_UNSOLVABLE

CSV_NAME, PARQUET_NAME = 'runs.csv', 'runs.parquet'
TEXT_COLUMNS = ('key', 'scene', 'scene_file', 'scene_hash', 'config', 'params', 'status', 'error', 'end_reason',
                'worker', 'command')


class Table:
    """The rows of a campaign's output folder: the ones done before, and those appended now."""

    def __init__(self, folder: Path, columns: Sequence[str]) -> None:
        self.folder = folder
        self.csv = folder / CSV_NAME
        self.parquet = folder / PARQUET_NAME
        self.rows: list[dict[str, Any]] = []
        self.columns = list(columns)
        if self.csv.is_file():
            with self.csv.open(newline='', encoding='utf-8') as f:
                reader = csv.DictReader(f)
                old_columns = list(reader.fieldnames or [])
                self.rows = [dict(r) for r in reader]
            for c in old_columns:
                if c not in self.columns:
                    self.columns.append(c)
            if old_columns != self.columns:           # new columns (another sweep): rewrite once
                self._rewrite_csv()
        else:
            self._rewrite_csv()

    @property
    def done_keys(self) -> set[str]:
        return {r['key'] for r in self.rows}

    def drop(self, keys: set[str]) -> None:
        """Forget the rows of ``keys`` (to run them again)."""
        self.rows = [r for r in self.rows if r['key'] not in keys]
        self._rewrite_csv()

    def _rewrite_csv(self) -> None:
        tmp = self.csv.with_suffix('.csv.tmp')
        with tmp.open('w', newline='', encoding='utf-8') as f:
            w = csv.DictWriter(f, fieldnames=self.columns, extrasaction='ignore')
            w.writeheader()
            for r in self.rows:
                w.writerow(_csv_values(r))
        os.replace(tmp, self.csv)

    def append(self, row: dict[str, Any]) -> None:
        """One finished run: appended to the CSV at once (flushed to disk)."""
        self.rows.append(row)
        with self.csv.open('a', newline='', encoding='utf-8') as f:
            csv.DictWriter(f, fieldnames=self.columns, extrasaction='ignore').writerow(_csv_values(row))
            f.flush()
            os.fsync(f.fileno())

    def frame(self) -> Any:
        """The rows as a pandas DataFrame with typed columns (read back from the CSV)."""
        import pandas as pd
        text = [c for c in TEXT_COLUMNS if c in self.columns]
        frame = pd.read_csv(self.csv, low_memory=False, dtype={c: str for c in text}, keep_default_na=False,
                            na_values={c: [''] for c in self.columns if c not in text})
        for c in ('reached_goal', 'collision', 'solvable', 'retryable'):
            if c in frame:
                frame[c] = frame[c].map({True: True, False: False, 'True': True, 'False': False})
        return frame

    def write_parquet(self) -> None:
        """Rewrite ``runs.parquet`` from every row (atomically: a reader never sees half a file)."""
        frame = self.frame()
        tmp = self.parquet.with_suffix('.parquet.tmp')
        frame.to_parquet(tmp, engine='pyarrow', index=False)
        os.replace(tmp, self.parquet)


def _csv_values(row: dict[str, Any]) -> dict[str, Any]:
    return {k: ('' if v is None else json.dumps(v) if isinstance(v, (dict, list)) else v) for k, v in row.items()}


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """The Wilson score interval of a success rate (95 % by default); (0, 1) for n = 0."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def succeeded(frame: Any) -> Any:
    """Per row: the run ran and reached the goal without a collision."""
    return (frame['status'] == STATUS_OK) & (frame['reached_goal'] == True) & (frame['collision'] != True)  # noqa: E712


def summary(frame: Any, passing_m: float = 2.0) -> str:
    """The printed summary: per configuration the success rate with its 95 % Wilson interval,
    clearance and time percentiles; then every failure with the command that reproduces it.
    """
    import numpy as np
    lines = []
    ran = frame[frame['status'] != STATUS_UNSOLVABLE]
    unsolvable = frame[frame['status'] == STATUS_UNSOLVABLE]
    lines.append(f'{len(frame)} rows: {int((frame["status"] == STATUS_OK).sum())} ran, '
                 f'{int((frame["status"] == "error").sum())} failed to run, '
                 f'{len(unsolvable)} generated scenes without a {passing_m:g} m-clear way (not run)')
    lines.append('')
    lines.append(f'| configuration | runs | success | 95 % CI | clear >= {passing_m:g} m '
                 '| clearance p5 / p50 / min [m] | time to goal p50 / p95 [s] | time / optimum p50 |')
    lines.append('| --- | --- | --- | --- | --- | --- | --- | --- |')
    for config, g in ran.groupby('config', sort=True):
        ok = succeeded(g)
        n, k = len(g), int(ok.sum())
        lo, hi = wilson_interval(k, n)
        clear = pd_num(g['min_clearance_m'])
        clear_ok = int((ok & (clear >= passing_m)).sum())
        t = pd_num(g.loc[ok, 'time_to_goal_s']).dropna()
        ratio = (pd_num(g.loc[ok, 'time_to_goal_s']) / pd_num(g.loc[ok, 'optimal_length_m'])).dropna()

        def pct(s: Any, q: float) -> str:
            return f'{np.percentile(s, q):.2f}' if len(s) else '—'
        c = clear.dropna()
        lines.append(f'| {config} | {n} | {k}/{n} = {k / n:.1%} | {lo:.1%} – {hi:.1%} | {clear_ok}/{n} '
                     f'| {pct(c, 5)} / {pct(c, 50)} / {(f"{c.min():.2f}" if len(c) else "—")} '
                     f'| {pct(t, 50)} / {pct(t, 95)} | {pct(ratio, 50)} s/m |')
    fails = ran[~succeeded(ran)]
    close = ran[succeeded(ran) & (pd_num(ran['min_clearance_m']) < passing_m)]
    lines.append('')
    if len(close):
        lines.append(f'{len(close)} runs reached the goal closer than {passing_m:g} m to an obstacle:')
        for _, r in close.iterrows():
            lines.append(f'- {r["scene"]} [{r["config"]}, seed {r["seed"]}, repeat {r["repeat"]}]: '
                         f'{float(r["min_clearance_m"]):.2f} m')
            lines.append(f'    {r["command"]}')
    if len(fails):
        lines.append(f'{len(fails)} runs did not succeed (each alone: the command after it):')
        for _, r in fails.iterrows():
            why = r['error'] if r['status'] != STATUS_OK else \
                ('collision' if r['collision'] == True else f'not reached ({r["end_reason"]})')  # noqa: E712
            lines.append(f'- {r["scene"]} [{r["config"]}, seed {r["seed"]}, repeat {r["repeat"]}]: {why}')
            lines.append(f'    {r["command"]}')
    else:
        lines.append('every run reached the goal without a collision')
    return '\n'.join(lines)


def pd_num(series: Any) -> Any:
    import pandas as pd
    return pd.to_numeric(series, errors='coerce')


def plot(frame: Any, folder: Path, sweep_columns: Sequence[str]) -> list[Path]:
    """PNG pictures: success rate per configuration (or sweep value) with its interval, the
    clearance distribution, time to goal against the optimal way's length.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    ran = frame[frame['status'] != STATUS_UNSOLVABLE].copy()
    ran['ok'] = succeeded(ran)
    out = []
    fig, ax = plt.subplots(figsize=(7, 4))
    groups = list(ran.groupby(sweep_columns[0] if len(sweep_columns) == 1 else 'config', sort=True))
    xs, rates, err_lo, err_hi = [], [], [], []
    for value, g in groups:
        k, n = int(g['ok'].sum()), len(g)
        lo, hi = wilson_interval(k, n)
        xs.append(str(value))
        rates.append(k / n)
        err_lo.append(max(k / n - lo, 0.0))
        err_hi.append(max(hi - k / n, 0.0))
    ax.errorbar(range(len(xs)), rates, yerr=[err_lo, err_hi], fmt='o', capsize=4)
    ax.set_xticks(range(len(xs)), xs, rotation=20, ha='right', fontsize=8)
    ax.set_ylim(-0.02, 1.02)
    ax.set_ylabel('success rate (95 % Wilson interval)')
    ax.set_xlabel(sweep_columns[0] if len(sweep_columns) == 1 else 'configuration')
    ax.grid(alpha=0.3)
    fig.tight_layout()
    out.append(folder / 'success_rate.png')
    fig.savefig(out[-1], dpi=100)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 4))
    for config, g in ran.groupby('config', sort=True):
        c = pd_num(g['min_clearance_m']).dropna()
        if len(c):
            ax.hist(c, bins=30, alpha=0.5, label=f'{config} ({len(c)})')
    ax.axvline(2.0, color='k', ls='--', lw=1, label='2 m')
    ax.set_xlabel('min clearance [m]')
    ax.set_ylabel('runs')
    ax.legend(fontsize=7)
    fig.tight_layout()
    out.append(folder / 'clearance.png')
    fig.savefig(out[-1], dpi=100)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 5))
    for config, g in ran[ran['ok']].groupby('config', sort=True):
        ax.scatter(pd_num(g['optimal_length_m']), pd_num(g['time_to_goal_s']), s=10, alpha=0.7, label=config)
    ax.set_xlabel('optimal 2 m-clear way [m]')
    ax.set_ylabel('time to goal [s]')
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    out.append(folder / 'time_vs_optimum.png')
    fig.savefig(out[-1], dpi=100)
    plt.close(fig)
    return out
