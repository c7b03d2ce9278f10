"""`--plots` for a run with Coulomb tips: contact.png, slip you can see.

Per tip four rows: the contact mode over time (rolling / stick / slip / separated as coloured bands,
switch times from the event log), the slip velocity s, the slip distance, and |lambda|/f against the
tip's mu_s and mu_k. The left column shows the first TRANSIENT seconds (where the switches are), the
right one the whole horizon, each on its own y scale (a 0.2 mm slip in the transient would vanish
next to a 100 mm slide); slip episodes are shaded in every panel, and a mode too short to see on a
column's scale gets a mark. The lines run through the output samples and the rows just before and
after each switch (solver/events.py), so a switch between two samples is drawn at its located time
(diamonds in the transient column; dots mark the samples when they are few there, with a note that a
finer output interval resolves the slip between them). The title carries the judged outcome
(plots.headline) and its reason.
"""
from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np

from blindgrasp.solver import events
from blindgrasp.plots import headline, save

TRANSIENT = 0.05                 # [s] the left column's span
VISIBLE = 0.004                  # a mode shorter than this share of a column is marked by a line too
SPARSE = 60                      # fewer output samples than this in it: dots and a note on resolution
MODE_COLOURS = {"rolling": "tab:green", "stick": "tab:blue", "slip": "tab:orange", "separated": "0.6"}
ROWS = [  # (what, column suffix, scale, y label)
    ("mode", None, 1.0, "mode"),
    ("slip", ".slip", 1e3, "slip velocity $s$ [mm/s]"),
    ("distance", ".slip_distance", 1e3, "slip distance [mm]"),
    ("ratio", ".friction_ratio", 1.0, r"$|\lambda|/f$ [1]"),
]


def coulomb_tips(result) -> list[str]:
    """The tips of the run that can slip (a slip distance, and modes the run logged)."""
    logged = result.stats.get("contacts") or {}
    return [t for t in result.info.get("tips", []) if f"{t}.slip_distance" in result.columns and t in logged]


def series(cols, tip, suffix):
    """(samples, y label override) of a row: a 3-D tip's slip velocity (columns .slip[1], .slip[2]
    along t_Y, t_Z) is drawn as its speed |s|."""
    if tip + suffix in cols:
        return cols[tip + suffix], None
    return np.hypot(cols[f"{tip}{suffix}[1]"], cols[f"{tip}{suffix}[2]"]), "slip speed $|s|$ [mm/s]"


def mode_spans(result, tip) -> list[tuple[float, float, str]]:
    """(start, end, mode) of the tip's modes from t = 0 to the end of the run, from the event log."""
    start = result.stats["contacts"][tip]["mode_at_start"]
    end = max([float(result.time[-1])] + [e["time"] for e in result.events])
    spans, t0, mode = [], 0.0, start
    for e in (e for e in result.events if e["component"] == tip):
        spans.append((t0, e["time"], mode))
        t0, mode = e["time"], e["after"]
    spans.append((t0, end, mode))
    return [s for s in spans if s[1] > s[0]]


def _limits(y):
    """y limits of a panel: its data over the column's span and 0, with a 5 % margin."""
    lo, hi = min(np.nanmin(y, initial=0.0), 0.0), max(np.nanmax(y, initial=0.0), 0.0)
    pad = 0.05 * (hi - lo) or 1.0
    return lo - pad, hi + pad


def contact_figure(prepared, result, title: str = "", summary: dict | None = None):
    """The figure (matplotlib Figure, no pyplot); summary: the judged outcome (default: judged here)."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    tips = coulomb_tips(result)
    summary = summary or result.summary()
    cols = events.table(result)
    t = cols["time"]
    horizon = float(result.info.get("stop_time") or t[-1])
    spans = (0.0, min(TRANSIENT, horizon)), (0.0, horizon)
    kind = cols.get("event", np.zeros(len(t)))        # no column: the run never switched
    sample, switch = kind == 0, kind > 0
    few = int(np.count_nonzero(sample & (t <= spans[0][1])))
    sparse = few < SPARSE                 # a coarse output grid: say so, and what resolves the slip
    note = (f"left column: dots are the {few} output samples in the first {spans[0][1] * 1e3:g} ms, diamonds the "
            f"located switches; a finer simulation.output_interval resolves the slip between them")
    heights = [0.35, 1, 1, 1] * len(tips)
    fig = Figure(figsize=(12, 1.9 * sum(heights) + 1.2))
    axes = fig.subplots(len(heights), 2, squeeze=False, gridspec_kw={"height_ratios": heights},
                        sharex="col")     # x tick labels at the bottom only (and cheaper); y per column:
                                          # the transient's slip would vanish on the horizon's scale
    p = result.p
    for i, tip in enumerate(tips):
        mu = {k: float(p[prepared.flat.p_index(f"{tip}.{k}")]) for k in ("mu_s", "mu_k")}
        modes = mode_spans(result, tip)
        for r, (what, suffix, scale, label) in enumerate(ROWS):
            row = axes[4 * i + r]
            for j, ax in enumerate(row):
                ax.set_xlim(*spans[j])
                if what == "mode":
                    for a, b, m in modes:
                        ax.axvspan(a, b, color=MODE_COLOURS[m], lw=0)
                        width = VISIBLE * (spans[j][1] - spans[j][0])
                        if b - a < width:          # too short to see: a 3 px mark (off the axis edge)
                            ax.axvline(a + width / 2, color=MODE_COLOURS[m], lw=3)
                    ax.set_yticks([])
                    ax.set_title(f"{tip}: contact mode" + (" (first 50 ms)" if j == 0 else " (horizon)"),
                                 fontsize=10, loc="left")
                    continue
                for a, b, m in modes:
                    if m == "slip":
                        ax.axvspan(a, b, color=MODE_COLOURS["slip"], alpha=0.12, lw=0)
                y, relabel = series(cols, tip, suffix)
                y = y * scale
                label = relabel or label
                ax.plot(t, y, "-", lw=1.1, color="k")
                ax.set_ylim(*_limits(y[(t >= spans[j][0]) & (t <= spans[j][1])]))   # what the column shows
                if j == 0:          # what was computed: the samples (when few) and this tip's switches
                    if sparse:
                        ax.plot(t[sample], y[sample], ".", ms=4, color="k")
                    mine = switch & np.isin(t, [e["time"] for e in result.events if e["component"] == tip])
                    ax.plot(t[mine], y[mine], "D", ms=4, mfc="w", mec="tab:red", mew=1)
                ax.grid(True, alpha=0.3)
                if what == "ratio":
                    ax.axhline(mu["mu_s"], color="tab:red", lw=1, label=fr"$\mu_s$ = {mu['mu_s']:g}")
                    ax.axhline(mu["mu_k"], color="tab:purple", lw=1, ls="--", label=fr"$\mu_k$ = {mu['mu_k']:g}")
                    ax.set_ylim(0, 1.15 * max(mu["mu_s"], np.nanmax(y, initial=0)))     # both columns alike
                    if j == 1:
                        ax.legend(fontsize=7, loc="best")
                else:
                    ax.axhline(0, color="k", lw=0.5)
            row[0].set_ylabel(label, fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("time $t$ [s]")
    fig.legend(handles=[Patch(color=c, label=m) for m, c in MODE_COLOURS.items()], loc="lower right",
               ncol=4, fontsize=8, frameon=False, bbox_to_anchor=(0.98, 0.02 / fig.get_figheight()))
    if sparse:                # below the panels, clear of the data and the title
        fig.text(0.08, 0.08 / fig.get_figheight(), textwrap.fill(note, 100), ha="left", va="bottom", fontsize=8,
                 color="0.3")
    head = headline(result, title, summary) + "\n" + textwrap.fill(summary["reason"], 150)
    height = fig.get_figheight()
    fig.suptitle(head, fontsize=10, x=0.06, ha="left", y=1 - 0.1 / height, va="top")
    top = 1 - (0.42 + 0.2 * (head.count("\n") + 1)) / height
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.95 / height, top=top, hspace=0.45, wspace=0.14)
    return fig


def contact_plot(prepared, result, path: str | Path, title: str = "", summary: dict | None = None) -> Path:
    """contact_figure as PNG (atomic)."""
    return save(contact_figure(prepared, result, title, summary), path)
