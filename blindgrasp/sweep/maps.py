"""Figures of a sweep, drawn from its table (DIR/results.parquet) and manifest alone:

- 2-D (two numeric axes): map_<x>_<y>.png, the cases coloured by outcome with the contours of a
  metric (settling time if any case settled, else the smallest normal force); with more axes, one
  map per pair at the first value of the others; an axis of names (variants, soft / rigid tips):
  every figure once per name, map_<x>_<y>_<name>.png;
- 1-D: <metric>.png, each metric against the parameter, the outcomes as bands behind it (one at a
  time: <axis>_<metric>.png, each axis's own cases);
- a threshold search: boundary.png, the boundary (with its bracket) against the other axis.
Units on every axis, log axes where the axis is log-spaced. The face's (matplotlib).
"""
from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np

from . import table as tables

TIMES = ("sim_time", "simulate_time", "wall_time")       # the machine's, not the physics': not drawn
COLOURS = {"converged": "#2ca02c", "not_settled": "#ff7f0e", "friction_exceeded": "#9467bd",
           "contact_lost": "#d62728", "failed": "#7f7f7f"}


def _label(name, unit):
    return f"{name} [{unit}]" if unit else name


def draw(out) -> list[Path]:
    """Draw every figure of the sweep in `out` into `out`; -> the files written."""
    import matplotlib.pyplot as plt
    written = []
    for path, fig in figures(out):
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
    return written


def figures(out) -> list[tuple[Path, object]]:
    """(path, matplotlib Figure) of every figure of the sweep in `out`, not yet saved."""
    import matplotlib
    matplotlib.use("Agg")
    out = Path(out)
    manifest = tables.read_manifest(out)
    rows = tables.read(out).to_pylist()
    axes = [a for a in manifest["axes"] if dict(manifest["columns"]).get(a["label"]) == "float64"]
    units = manifest.get("units", {})
    written = []
    if manifest.get("find") and (out / "boundary.json").exists():
        written.append(_boundary(out, manifest, json.loads((out / "boundary.json").read_text()), units))
        return written
    # an axis of names (variants: soft / rigid tips): the figures once per name (per combination)
    named = [a for a in manifest["axes"] if a not in axes and a.get("values")
             and manifest["sampling"][0] != "one_at_a_time"]     # there each axis has its own figures
    for combo in itertools.product(*[a["values"] for a in named]):
        chosen = {a["label"]: v for a, v in zip(named, combo)}
        mine = [r for r in rows if all(r[k] == v for k, v in chosen.items())]
        written += _figures(out, axes, mine, manifest, units, chosen)
    return written


def _figures(out, axes, rows, manifest, units, chosen):
    """The figures of rows that share the values `chosen` of the named axes (none: every row)."""
    tag = "".join(f"_{_safe(str(v))}" for v in chosen.values())
    written = []
    if manifest["sampling"][0] == "one_at_a_time":          # each axis alone: its cases, 1-D
        for a in axes:
            mine = [r for r in rows if r[a["label"]] is not None]
            if len(mine) > 1:
                written += _lines(out, a, mine, manifest, units, prefix=f"{_safe(a['label'])}{tag}_")
    elif len(axes) >= 2:
        for a, b in itertools.combinations(axes, 2):
            rest = [c for c in axes if c["label"] not in (a["label"], b["label"])]
            firsts = {c["label"]: min(r[c["label"]] for r in rows) for c in rest}
            sel = [r for r in rows if all(r[k] == v for k, v in firsts.items())]
            written.append(_map(out, a, b, sel, manifest, units, {**chosen, **firsts}, tag))
    elif len(axes) == 1:
        written += _lines(out, axes[0], rows, manifest, units, prefix=tag.lstrip("_") + "_" if tag else "")
    return written


def _metric(manifest, rows):
    names = [m for m in manifest["metrics"] if m not in ("outcome", *TIMES)]
    for m in ("settling_time", "min_normal_force"):
        if m in names and any(r.get(m) is not None for r in rows):
            return m
    return next((m for m in names if any(r.get(m) is not None for r in rows)), None)


def _scale(ax, a, which):
    if a.get("scale") == "log":
        (ax.set_xscale if which == "x" else ax.set_yscale)("log")


def _legend(ax, present):
    from matplotlib.patches import Patch
    ax.legend(handles=[Patch(color=COLOURS[o], label=o) for o in COLOURS if o in present], fontsize=7,
              loc="upper left", bbox_to_anchor=(1.01, 1.0))


def _map(out, a, b, rows, manifest, units, fixed, tag=""):
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    x = np.array([r[a["label"]] for r in rows], float)
    y = np.array([r[b["label"]] for r in rows], float)
    ax.scatter(x, y, c=[COLOURS.get(r["outcome"], "k") for r in rows], s=140, marker="s", edgecolors="none")
    metric = _metric(manifest, rows)
    if metric:
        z = np.array([np.nan if r.get(metric) is None else r[metric] for r in rows], float)
        ok = np.isfinite(z)
        if ok.sum() >= 4 and len(set(x[ok])) > 1 and len(set(y[ok])) > 1:
            tx = np.log10(x[ok]) if a.get("scale") == "log" else x[ok]
            ty = np.log10(y[ok]) if b.get("scale") == "log" else y[ok]
            import matplotlib.tri as mtri
            try:
                tri = mtri.Triangulation(tx, ty)
                tri.x, tri.y = x[ok], y[ok]          # contour in the data's coordinates
                cs = ax.tricontour(tri, z[ok], levels=6, colors="k", linewidths=0.8)
                ax.clabel(cs, fontsize=7, fmt="%.3g")
            except (ValueError, RuntimeError):
                pass
        ax.set_title(f"{manifest['name']}: outcome; contours: {_label(metric, units.get(metric, ''))}"
                     + ("\n" + ", ".join(f"{k} = {_shown(v)}" for k, v in fixed.items()) if fixed else ""),
                     fontsize=9)
    _scale(ax, a, "x")
    _scale(ax, b, "y")
    ax.set_xlabel(_label(a["label"], units.get(a["label"], "")))
    ax.set_ylabel(_label(b["label"], units.get(b["label"], "")))
    _legend(ax, {r["outcome"] for r in rows})
    fig.tight_layout()
    return out / f"map_{_safe(a['label'])}_{_safe(b['label'])}{tag}.png", fig


def _bands(ax, x, outcomes, log):
    order = np.argsort(x)
    xs, os_ = x[order], [outcomes[i] for i in order]
    edges = (np.sqrt(xs[1:] * xs[:-1]) if log else 0.5 * (xs[1:] + xs[:-1])) if len(xs) > 1 else np.array([])
    lo = np.concatenate([[xs[0]], edges])
    hi = np.concatenate([edges, [xs[-1]]])
    for l, h, o in zip(lo, hi, os_):
        ax.axvspan(l, h, color=COLOURS.get(o, "k"), alpha=0.25, lw=0)


def _lines(out, a, rows, manifest, units, prefix=""):
    import matplotlib.pyplot as plt
    x = np.array([r[a["label"]] for r in rows], float)
    written = []
    for m in manifest["metrics"]:
        if m in ("outcome", *TIMES):
            continue
        y = np.array([np.nan if r.get(m) is None else r[m] for r in rows], float)
        if not np.isfinite(y).any():
            continue
        fig, ax = plt.subplots(figsize=(7, 4))
        _bands(ax, x, [r["outcome"] for r in rows], a.get("scale") == "log")
        order = np.argsort(x)
        ax.plot(x[order], y[order], "k.-")
        _scale(ax, a, "x")
        ax.set_xlabel(_label(a["label"], units.get(a["label"], "")))
        ax.set_ylabel(_label(m, units.get(m, "")))
        ax.set_title(f"{manifest['name']}: {m} (bands: outcome)", fontsize=9)
        _legend(ax, {r["outcome"] for r in rows})
        fig.tight_layout()
        written.append((out / f"{prefix}{_safe(m)}.png", fig))
    return written


def _boundary(out, manifest, boundary, units):
    import matplotlib.pyplot as plt
    axis = manifest["find"]["axis"]
    others = [a for a in manifest["axes"] if a["label"] != axis]
    found = [b for b in boundary if b["boundary"] is not None]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    searched = next(a for a in manifest["axes"] if a["label"] == axis)
    if others:
        o = others[0]
        xs = np.array([b[o["label"]] for b in found], float)
        ys = np.array([b["boundary"] for b in found], float)
        bad = np.array([b["not_holding"] for b in found], float)
        order = np.argsort(xs)
        ax.plot(xs[order], ys[order], "k.-", label="boundary (holding end)")
        ax.fill_between(xs[order], np.minimum(ys, bad)[order], np.maximum(ys, bad)[order], color="C0", alpha=0.3,
                        label="bracket")
        _scale(ax, o, "x")
        _scale(ax, searched, "y")
        ax.set_xlabel(_label(o["label"], units.get(o["label"], "")))
        ax.set_ylabel(_label(axis, units.get(axis, "")))
        ax.legend(fontsize=8)
    else:
        for b in found:
            ax.axvline(b["boundary"], color="k")
            ax.axvspan(min(b["boundary"], b["not_holding"]), max(b["boundary"], b["not_holding"]), color="C0", alpha=0.3)
        _scale(ax, searched, "x")
        ax.set_xlabel(_label(axis, units.get(axis, "")))
        ax.set_yticks([])
    ax.set_title(f"{manifest['name']}: where {' / '.join(manifest['find']['holds'])} begins", fontsize=9)
    fig.tight_layout()
    return out / "boundary.png", fig


def _shown(v) -> str:
    return f"{v:g}" if isinstance(v, (int, float)) else str(v)


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name)
