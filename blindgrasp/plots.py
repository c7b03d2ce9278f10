"""Figures of a Result (the face's: nothing below it imports matplotlib), drawn with matplotlib's
object API (no pyplot: cheaper to import, no global state): the paper's Fig. 4, a grid of panels from
a panel spec (the 3-D runs' Fig. 6/7 layout) and the joints figure (joint angles, torques, contact
forces). Each `*_figure` returns the matplotlib Figure (what the tests read: axes titles, lines); the
writers save it as PNG.

Every panel is a pair of axes on one y scale: on the left the first TRANSIENT seconds (the forces
load and the tips switch there; on the horizon's scale that is a spike at t = 0), on the right the
whole horizon with that stretch shaded and, where the judgement has one, the quantity's settling time
as a dotted line. The y label carries the unit (result.info["units"]); the figure's first title line
is the judged outcome (solver/outcome.py), e.g. "paper_2d - converged (settled at 2.95 s)".
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from blindgrasp.solver import Result
from blindgrasp.solver.files import atomic_path

TRANSIENT = 0.2          # [s] the left column of a panel: the forces load and the tips switch in it
TRANSIENT_SAMPLES = 25   # ... widened to hold this many output samples (paper_3d samples every 20 ms)
SHADE = "0.92"           # the transient's stretch on the horizon axes
GAP = 0.7                # [in] between rows of panels: a caption and tick labels
FIG4_PANELS = [  # (column, panel caption: letter and symbol, unit if the run's units lack it)
    ("dY", "(a) $Y'_1 - Y'_2$", "m"),
    ("theta", r"(b) $\theta$", "rad"),
    ("delta_f1", r"(c) $\Delta f'_1$", "N"),
    ("delta_f2", r"(d) $\Delta f'_2$", "N"),
    ("delta_lambda1", r"(e) $\Delta\lambda'_1$", "N"),
    ("delta_lambda2", r"(f) $\Delta\lambda'_2$", "N"),
    ("delta_M", r"(g) $\Delta M$", "kg"),
    ("delta_N1", r"(h) $\Delta N'_1$", "N"),
    ("delta_N2", r"(i) $\Delta N'_2$", "N"),
    ("S", r"(j) $S'$", "N.m"),
]


def unit_text(unit: str) -> str:
    """A unit as the axes print it: "N.m" -> "N·m"; "1" (dimensionless) stays "1"."""
    return unit.replace(".", r"$\cdot$")


def unit_of(result: Result, col: str, default: str = "") -> str:
    """The column's unit from the run (result.info["units"], as results.units.json), else `default`."""
    return (result.info.get("units") or {}).get(col) or default


def outcome_phrase(summary: dict) -> str:
    """The judged outcome in a few words: "converged (settled at 2.95 s)", "contact lost (tip1 at
    t = 0.12 s)", "not settled (2 of 10 quantities still moving at 6 s)", ..."""
    o, s = summary["outcome"], summary
    if o == "converged":
        times = [v for v in (s.get("settling_time") or {}).values() if v is not None]
        return f"converged (settled at {max(times):.3g} s)" if times else "converged"
    if o == "not_settled":
        settled = s.get("settled") or {}
        moving = [n for n, ok in settled.items() if not ok]
        if moving:
            which = moving[0] if len(moving) == 1 else f"{len(moving)} of {len(settled)} quantities"
            return f"not settled ({which} still moving at {s['horizon']['stop_time']:g} s)"
        return f"not settled (ended at t = {s['horizon']['reached']:.4g} s)"
    if o == "friction_exceeded":
        tip, d = s["max_friction_ratio_tip"], s["friction"][s["max_friction_ratio_tip"]]
        return f"friction exceeded ({tip}: |λ|/f up to {d['max_ratio']:.3g} > μ = {d['limit']:g})"
    if o == "contact_lost":
        return f"contact lost ({s['contact_lost_tip']} at t = {s['contact_lost_at']:.4g} s)"
    return f"failed (the solver stopped at t = {s['horizon']['reached']:.4g} s)"


def headline(result: Result, title: str = "", summary: dict | None = None) -> str:
    """The figure's title: "<scenario> - <outcome phrase>" over `title` (description, --set line)."""
    summary = summary or result.summary()
    name = summary["scenario"]["name"] or result.info.get("name") or "run"
    return f"{name} — {outcome_phrase(summary)}" + (f"\n{title}" if title else "")


def horizon_of(result: Result) -> float:
    """The run's horizon [s] (its stop time; the last sample if it has none)."""
    return float(result.info.get("stop_time") or (result.time[-1] if len(result.time) else 1.0))


def transient_span(result: Result) -> float:
    """The left columns' span [s]: TRANSIENT, widened to TRANSIENT_SAMPLES output intervals, at most
    half the horizon (a short run is mostly transient)."""
    t = np.asarray(result.time, float)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    return min(max(TRANSIENT, TRANSIENT_SAMPLES * dt), horizon_of(result) / 2)


class Pair:
    """One panel: the transient axes `first` (0..span) and the horizon axes `whole` (0..horizon),
    sharing the y scale; what is drawn goes to both."""

    def __init__(self, first, whole):
        self.first, self.whole = first, whole

    def plot(self, t, y, *args, **kw):
        self.first.plot(t, y, *args, **kw)
        return self.whole.plot(t, y, *args, **kw)[0]

    def caption(self, text: str, ylabel: str):
        self.first.set_title(text, fontsize=10, loc="left")
        self.first.set_ylabel(ylabel, fontsize=9)

    def finish(self, span: float, horizon: float, settled_at=None, switches=()):
        """Limits, grid, zero line; the transient's stretch shaded on the horizon axes; the settling
        time (dotted, said in the right-hand title); the contact mode switches' times (red ticks)."""
        for ax in (self.first, self.whole):
            ax.grid(True, alpha=0.3)
            ax.axhline(0, color="k", lw=0.5)
        if len(switches):
            self.first.plot(switches, np.full(len(switches), 0.975), "v", ms=5, color="tab:red", clip_on=False,
                            transform=self.first.get_xaxis_transform())      # just inside the top edge
        self.first.set_xlim(0, span)
        self.whole.set_xlim(0, horizon)
        self.whole.axvspan(0, span, color=SHADE, lw=0, zorder=0)
        self.whole.tick_params(labelleft=False)
        from matplotlib.ticker import MaxNLocator
        self.whole.xaxis.set_major_locator(MaxNLocator(nbins="auto", steps=[1, 2, 2.5, 5, 10], prune="lower"))
        if settled_at is not None:     # the judgement's settling time (solver/outcome.py), labelled
            self.whole.axvline(settled_at, color="0.35", lw=0.9, ls=":")
            self.whole.set_title(f"settled at {settled_at:.3g} s (dotted)", fontsize=8, loc="right", color="0.35")

    def legend(self, **kw):
        if self.whole.lines:
            self.whole.legend(fontsize=7, **kw)


def pairs(fig, rows: int, cols: int, n: int | None = None) -> list[Pair]:
    """rows x cols panels (the first n), each a Pair: the transient axes a third of the panel's width;
    the transient axes share x, the horizon axes share x; x tick labels on each column's last panel."""
    n = rows * cols if n is None else n
    outer = fig.add_gridspec(rows, cols)
    pairs, first, whole = [], None, None
    for k in range(n):
        inner = outer[k // cols, k % cols].subgridspec(1, 2, width_ratios=(1, 2), wspace=0.06)
        a = fig.add_subplot(inner[0], sharex=first)
        b = fig.add_subplot(inner[1], sharex=whole, sharey=a)
        first, whole = first or a, whole or b
        pairs.append(Pair(a, b))
    for k, pair in enumerate(pairs):
        last = k + cols >= n                  # nothing below it in its column
        for ax in (pair.first, pair.whole):
            ax.tick_params(labelbottom=last, labelsize=8)
        if last:
            pair.first.set_xlabel("$t$ [s]", fontsize=9)
            pair.whole.set_xlabel("time $t$ [s]", fontsize=9)
    return pairs


def figure(size):
    from matplotlib.figure import Figure     # Agg canvas by default; no display needed
    return Figure(figsize=size)


def decorate(fig, result: Result, title: str, summary: dict | None, rows: int):
    """Title (the judged outcome over `title`), what the left columns show, a red note if the run
    stopped early, fixed margins and gaps between the `rows` rows of panels (in inches)."""
    width, height = fig.get_figwidth(), fig.get_figheight()
    left = 0.95 / width                          # room for a y label and ticks like -0.0015
    head = headline(result, title, summary)
    fig.suptitle(head, fontsize=11, y=1 - 0.1 / height, va="top")
    span = transient_span(result)
    few = int(np.count_nonzero(np.asarray(result.time, float) <= span))
    marks = "; red ticks: contact mode switches" if len(switches(result)) else ""
    fig.text(left, 0.02 / height, f"left of each panel: the first {span:g} s ({few} output samples; shaded on "
             f"the horizon's axes){marks}", ha="left", va="bottom", fontsize=8, color="0.3")
    stopped = result.status != "ok"             # the solver's message in red, on a line of its own
    if stopped:
        fig.text(left, 0.2 / height, result.message[:160], ha="left", va="bottom", color="red", fontsize=8)
    # fixed margins instead of constrained layout: the same look at half the cost
    top = 1 - (0.35 + 0.2 * (head.count("\n") + 1)) / height
    bottom = (0.62 + 0.18 * stopped) / height
    axes_height = ((top - bottom) * height - GAP * (rows - 1)) / rows
    fig.subplots_adjust(left=left, right=1 - 0.25 / width, bottom=bottom, top=top, hspace=GAP / axes_height,
                        wspace=0.16)
    return fig


def switches(result: Result) -> np.ndarray:
    """The times of the run's contact mode switches (result.events; none without Coulomb tips)."""
    return np.array([e["time"] for e in (result.events or [])], float)


def _settled_at(summary: dict, cols) -> float | None:
    """The latest settling time of the columns the judgement has one for (None: none has)."""
    times = [summary["settling_time"].get(c) for c in cols if c in (summary.get("settling_time") or {})]
    times = [t for t in times if t is not None]
    return max(times) if times else None


def fig4_figure(result: Result, title: str = "", summary: dict | None = None):
    """The ten panels of the paper's Fig. 4 (transient responses of the principal variables)."""
    missing = [col for col, _, _ in FIG4_PANELS if col not in result.columns]
    if missing:
        raise ValueError(f"fig4 needs the grasp quantities ({', '.join(missing)}), which a run has only "
                         "with a BlindGraspController; kind='joints' plots any finger system")
    summary = summary or result.summary()
    fig = figure((14, 13))
    span, horizon = transient_span(result), horizon_of(result)
    for pair, (col, caption, unit) in zip(pairs(fig, 5, 2), FIG4_PANELS):
        pair.plot(result.time, result.columns[col], lw=1.2)
        symbol = caption.split(" ", 1)[1]
        pair.caption(caption, f"{symbol} [{unit_text(unit_of(result, col, unit))}]")
        pair.finish(span, horizon, _settled_at(summary, [col]), switches(result))
    return decorate(fig, result, title, summary, 5)


def fig4(result: Result, path: str | Path, title: str = "", summary: dict | None = None) -> Path:
    """fig4_figure as PNG."""
    return save(fig4_figure(result, title, summary), path)


def panel_figure(result: Result, spec, title: str = "", ncols: int = 2, summary: dict | None = None):
    """A grid of panels from a panel spec [(title, [columns], unit), ...]: one line per column
    (labelled by its name when a panel has several), captioned by the spec's title, the unit on the
    y axis, in the spec's order row by row. A column the run lacks is a ValueError naming it (a
    figure never silently loses a line)."""
    missing = [col for _, cols, _ in spec for col in cols if col not in result.columns]
    if missing:
        raise ValueError(f"the panel spec needs the columns {', '.join(missing)}, which this run does not have")
    summary = summary or result.summary()
    rows = -(-len(spec) // ncols)
    fig = figure((7 * ncols, 2.5 * rows + 0.5))
    span, horizon = transient_span(result), horizon_of(result)
    for pair, (label, cols, unit) in zip(pairs(fig, rows, ncols, len(spec)), spec):
        for col in cols:
            pair.plot(result.time, result.columns[col], lw=1.2, label=col)
        pair.caption(label, f"[{unit_text(unit_of(result, cols[0], unit))}]")
        pair.finish(span, horizon, _settled_at(summary, cols), switches(result))
        if len(cols) > 1:
            pair.legend(ncol=min(len(cols), 3))
    return decorate(fig, result, title, summary, rows)


def fig6_figure(result: Result, title: str = "", summary: dict | None = None):
    """The 3-D runs' transient responses in the layout of the paper's Figs. 6 and 7 (the panel spec
    PANELS_3D of solver/diagnostics3d.py)."""
    from blindgrasp.solver.diagnostics3d import PANELS_3D
    return panel_figure(result, PANELS_3D, title, summary=summary)


def fig6(result: Result, path: str | Path, title: str = "", summary: dict | None = None) -> Path:
    """fig6_figure as PNG."""
    return save(fig6_figure(result, title, summary), path)


def save(fig, path) -> Path:
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    return path


def _indexed(cols, prefix):
    """[prefix[1], prefix[2], ...] present in cols, in order."""
    pat = re.compile(re.escape(prefix) + r"\[(\d+)\]$")
    found = sorted((int(m.group(1)), n) for n in cols if (m := pat.match(n)))
    return [n for _, n in found]


def joints_figure(result: Result, title: str = "", summary: dict | None = None):
    """Joint angles q_i, joint torques u_i, normal forces f_i and tangential forces: lambda_i of a
    planar tip, lambda_Yi and lambda_Zi (dashed) of a spatial one (SoftTip3D)."""
    c, t = result.columns, result.time
    fingers = result.info.get("fingers") or sorted({n.split(".")[0] for n in c if re.match(r"^\w+\.q\[\d+\]$", n)})
    tips = result.info.get("tips") or sorted({n.split(".")[0] for n in c if re.match(r"^\w+\.lambda(_Y)?$", n)})
    fig = figure((14, 7))
    pq, pu, pf, pl = pairs(fig, 2, 2)
    drawn = {pq: [], pu: [], pf: [], pl: []}           # the columns of each panel (their unit labels it)

    def draw(pair, col, label, style="-", lw=1.2):
        pair.plot(t, c[col], style, lw=lw, label=label)
        drawn[pair].append(col)

    for f in fingers:
        for k, n in enumerate(_indexed(c, f"{f}.q")):
            draw(pq, n, f"{f} $q_{{{k + 1}}}$", lw=1.1)
        for k, n in enumerate(_indexed(c, f"{f}.torque.u")):
            draw(pu, n, f"{f} $u_{{{k + 1}}}$", lw=1.1)
    for i, tip in enumerate(tips, start=1):
        if f"{tip}.f" in c:
            draw(pf, f"{tip}.f", f"{tip} $f_{i}$")
        if f"{tip}.lambda" in c:
            draw(pl, f"{tip}.lambda", f"{tip} $\\lambda_{i}$")
        for axis, style in (("Y", "-"), ("Z", "--")):
            if f"{tip}.lambda_{axis}" in c:
                draw(pl, f"{tip}.lambda_{axis}", f"{tip} $\\lambda_{{{axis}{i}}}$", style)
    span, horizon = transient_span(result), horizon_of(result)
    for pair, caption, symbol, unit in ((pq, "(a) joint angles", "$q$", "rad"), (pu, "(b) joint torques", "$u$", "N.m"),
                                        (pf, "(c) normal forces", "$f_i$", "N"),
                                        (pl, "(d) tangential forces", r"$\lambda_i$", "N")):
        cols = drawn[pair]
        pair.caption(caption, f"{symbol} [{unit_text(unit_of(result, cols[0], unit) if cols else unit)}]")
        pair.finish(span, horizon, switches=switches(result))
        pair.legend(ncol=2)
    return decorate(fig, result, title, summary, 2)


def joints(result: Result, path: str | Path, title: str = "", summary: dict | None = None) -> Path:
    """joints_figure as PNG."""
    return save(joints_figure(result, title, summary), path)


FIGURES = {"fig4": fig4, "fig6": fig6, "joints": joints}


def plot(result: Result, path, title: str = "", kind: str = "fig4", summary: dict | None = None) -> Path:
    """A figure of `result` as PNG: kind "fig4" (the paper's ten panels), "fig6" (a 3-D run's
    panels) or "joints" (joint angles, torques, contact forces f_i and lambda_i). summary: the
    judged outcome for the title (default: result.summary())."""
    return FIGURES[kind](result, path, title or result.info.get("title", ""), summary)


def recorded_figure(result: Result, units: dict, title: str = ""):
    """The recorded outputs of a system of FMUs (no grasp, no judged outcome): one panel per unit
    (the outputs sharing a unit on one y scale, the unit on the axis), outputs without a unit one
    panel per slave; one line per output, labelled by its name. The title says how the run ended."""
    groups: dict[str, list[str]] = {}
    for col in (c for c in result.columns if c != "time"):
        unit = units.get(col)
        groups.setdefault(f"[{unit_text(unit)}]" if unit else f"{col.partition('.')[0]} (no unit)", []).append(col)
    fig = figure((9, 2.2 * max(len(groups), 1) + 1.2))
    axes = fig.subplots(max(len(groups), 1), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (label, cols) in zip(axes, groups.items()):
        for col in cols:
            ax.plot(result.time, result.columns[col], lw=1.2, label=col,
                    drawstyle="steps-post" if np.all(np.mod(result.columns[col], 1) == 0) else "default")
        ax.set_ylabel(label, fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="best", ncol=min(len(cols), 3))
    axes[-1].set_xlabel("time $t$ [s]", fontsize=9)
    fig.suptitle(title, fontsize=10)
    if result.status != "ok":
        fig.text(0.01, 0.005, result.message[:160], ha="left", va="bottom", color="red", fontsize=8)
    fig.tight_layout(rect=(0, 0.03, 1, 0.97))
    return fig
