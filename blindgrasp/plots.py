"""Figures of a Result (the face's: nothing below it imports matplotlib), drawn with matplotlib's
object API (no pyplot: cheaper to import, no global state): the paper's Fig. 4, a grid of panels from a panel spec (the 3-D runs' Fig. 6/7 layout) and
the joints figure (joint angles, torques, contact forces). Each `*_figure` returns the matplotlib
Figure (what the tests read: axes titles, lines); the writers save it as PNG."""
from __future__ import annotations

import re
from pathlib import Path

from blindgrasp.solver import Result
from blindgrasp.solver.files import atomic_path

FIG4_PANELS = [  # (column, title with symbol and unit)
    ("dY", "(a) $Y'_1 - Y'_2$ [m]"),
    ("theta", r"(b) $\theta$ [rad]"),
    ("delta_f1", r"(c) $\Delta f'_1$ [N]"),
    ("delta_f2", r"(d) $\Delta f'_2$ [N]"),
    ("delta_lambda1", r"(e) $\Delta\lambda'_1$ [N]"),
    ("delta_lambda2", r"(f) $\Delta\lambda'_2$ [N]"),
    ("delta_M", r"(g) $\Delta M$ [kg]"),
    ("delta_N1", r"(h) $\Delta N'_1$ [N]"),
    ("delta_N2", r"(i) $\Delta N'_2$ [N]"),
    ("S", r"(j) $S'$ [N$\cdot$m]"),
]


def _figure(rows, cols, size):
    from matplotlib.figure import Figure     # Agg canvas by default; no display needed
    fig = Figure(figsize=size)
    return fig, fig.subplots(rows, cols, sharex=True, squeeze=False)


def _finish(fig, result: Result, path, title: str):
    """Title, a red note if the run stopped early, fixed margins (in inches), atomic PNG."""
    return _save(_decorate(fig, result, title), path)


def _decorate(fig, result: Result, title: str):
    """Title, a red note if the run stopped early, fixed margins (in inches)."""
    height = fig.get_figheight()
    if title:
        fig.suptitle(title, fontsize=11, y=1 - 0.1 / height, va="top")
    if result.status != "ok":
        fig.text(0.5, 0.005, result.message[:160], ha="center", color="red", fontsize=8)
    # fixed margins instead of constrained layout: the same look at half the cost
    top = 1 - (0.35 + (0.2 * (title.count("\n") + 1) if title else 0)) / height
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.55 / height, top=top, hspace=0.35, wspace=0.3)
    return fig


def fig4(result: Result, path: str | Path, title: str = "") -> Path:
    """The ten panels of the paper's Fig. 4 (transient responses of the principal variables)."""
    missing = [col for col, _ in FIG4_PANELS if col not in result.columns]
    if missing:
        raise ValueError(f"fig4 needs the grasp quantities ({', '.join(missing)}), which a run has only "
                         "with a BlindGraspController; kind='joints' plots any finger system")
    fig, axes = _figure(5, 2, (10, 13))
    for ax, (col, label) in zip(axes.flat, FIG4_PANELS):
        ax.plot(result.time, result.columns[col], lw=1.2)
        ax.set_title(label, fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.axhline(0, color="k", lw=0.5)
    for ax in axes[-1]:
        ax.set_xlabel("time $t$ [s]")
    return _finish(fig, result, path, title)


def panel_figure(result: Result, spec, title: str = "", ncols: int = 2):
    """A grid of panels from a panel spec [(title, [columns], unit), ...]: one line per column
    (labelled by its name when a panel has several), titled "title [unit]", in the spec's order row
    by row. A column the run lacks is a ValueError naming it (a figure never silently loses a line)."""
    missing = [col for _, cols, _ in spec for col in cols if col not in result.columns]
    if missing:
        raise ValueError(f"the panel spec needs the columns {', '.join(missing)}, which this run does not have")
    rows = -(-len(spec) // ncols)
    fig, axes = _figure(rows, ncols, (5 * ncols, 2.5 * rows + 0.5))
    for ax, (label, cols, unit) in zip(axes.flat, spec):
        for col in cols:
            ax.plot(result.time, result.columns[col], lw=1.2, label=col)
        ax.set_title(label + (f" [{unit}]" if unit not in ("", "1") else ""), fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.axhline(0, color="k", lw=0.5)
        if len(cols) > 1:
            ax.legend(fontsize=7, ncol=min(len(cols), 3))
    for ax in axes.flat[len(spec):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("time $t$ [s]")
    for k in range(len(spec) - ncols, len(spec)):       # the last row may be partial: label its bottoms
        if k >= 0:
            axes.flat[k].set_xlabel("time $t$ [s]")
            axes.flat[k].xaxis.set_tick_params(labelbottom=True)
    return _decorate(fig, result, title)


def fig6_figure(result: Result, title: str = ""):
    """The 3-D runs' transient responses in the layout of the paper's Figs. 6 and 7 (the panel spec
    PANELS_3D of solver/diagnostics3d.py)."""
    from blindgrasp.solver.diagnostics3d import PANELS_3D
    return panel_figure(result, PANELS_3D, title)


def fig6(result: Result, path: str | Path, title: str = "") -> Path:
    """fig6_figure as PNG."""
    return _save(fig6_figure(result, title), path)


def _save(fig, path) -> Path:
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    return path


def _indexed(cols, prefix):
    """[prefix[1], prefix[2], ...] present in cols, in order."""
    pat = re.compile(re.escape(prefix) + r"\[(\d+)\]$")
    found = sorted((int(m.group(1)), n) for n in cols if (m := pat.match(n)))
    return [n for _, n in found]


def joints_figure(result: Result, title: str = ""):
    """Joint angles q_i, joint torques u_i, normal forces f_i and tangential forces: lambda_i of a
    planar tip, lambda_Yi and lambda_Zi (dashed) of a spatial one (SoftTip3D)."""
    c, t = result.columns, result.time
    fingers = result.info.get("fingers") or sorted({n.split(".")[0] for n in c if re.match(r"^\w+\.q\[\d+\]$", n)})
    tips = result.info.get("tips") or sorted({n.split(".")[0] for n in c if re.match(r"^\w+\.lambda(_Y)?$", n)})
    fig, axes = _figure(2, 2, (10, 7))
    (aq, au), (af, al) = axes
    for f in fingers:
        for k, n in enumerate(_indexed(c, f"{f}.q")):
            aq.plot(t, c[n], lw=1.1, label=f"{f} $q_{{{k + 1}}}$")
        for k, n in enumerate(_indexed(c, f"{f}.torque.u")):
            au.plot(t, c[n], lw=1.1, label=f"{f} $u_{{{k + 1}}}$")
    for i, tip in enumerate(tips, start=1):
        if f"{tip}.f" in c:
            af.plot(t, c[f"{tip}.f"], lw=1.2, label=f"{tip} $f_{i}$")
        if f"{tip}.lambda" in c:
            al.plot(t, c[f"{tip}.lambda"], lw=1.2, label=f"{tip} $\\lambda_{i}$")
        for axis, style in (("Y", "-"), ("Z", "--")):
            if f"{tip}.lambda_{axis}" in c:
                al.plot(t, c[f"{tip}.lambda_{axis}"], style, lw=1.2, label=f"{tip} $\\lambda_{{{axis}{i}}}$")
    for ax, label in ((aq, "(a) joint angles $q$ [rad]"), (au, "(b) joint torques $u$ [N$\\cdot$m]"),
                      (af, "(c) normal forces $f_i$ [N]"), (al, r"(d) tangential forces $\lambda_i$ [N]")):
        ax.set_title(label, fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.axhline(0, color="k", lw=0.5)
        if ax.lines:
            ax.legend(fontsize=7, ncol=2)
    for ax in axes[-1]:
        ax.set_xlabel("time $t$ [s]")
    return _decorate(fig, result, title)


def joints(result: Result, path: str | Path, title: str = "") -> Path:
    """joints_figure as PNG."""
    return _save(joints_figure(result, title), path)


FIGURES = {"fig4": fig4, "fig6": fig6, "joints": joints}


def plot(result: Result, path, title: str = "", kind: str = "fig4") -> Path:
    """A figure of `result` as PNG: kind "fig4" (the paper's ten panels), "fig6" (a 3-D run's
    panels) or "joints" (joint angles, torques, contact forces f_i and lambda_i)."""
    return FIGURES[kind](result, path, title or result.info.get("title", ""))
