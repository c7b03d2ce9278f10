"""The MuJoCo plant's run (`blindgrasp cosim SCENARIO --plant mujoco`) in our result's terms, and its figure.

monolithic_columns (cosim_report) evaluates every column on the co-simulated states, so on MuJoCo's
states it gives our model's geometry there (contact points, Y, deformation dx, the slip velocity of the
tip's material point at the contact, M_hat, N_hat of the law) but our tip law's forces. Here the force
columns are MuJoCo's instead: tipK.f, tipK.lambda, tipK.force, tipK.friction_ratio, and the paper's
quantities that involve them (f_i, lambda_i, Delta f'_i, Delta lambda'_i, friction_ratio_i) are
re-evaluated with MuJoCo's contact forces in place of our law's (grasp_diagnostics with those symbols).
tipK.slip is MuJoCo's too (the tip's material point against the face's at
MuJoCo's contact point). The judgement's contact check starts where both tips first touched in MuJoCo (`contact_from`): its
linearised contact is zero-force at a penetration dx_d (1 - 1/n), so the scenario's "just touching"
start is a small gap there (cosim/mujoco_plant.py).

`plant_figure` draws the IDAS plant and the MuJoCo plant under the same controller FMU: normal forces,
theta, M_hat, the friction each needs (|lambda_i| / f_i), the slip velocity and distance MuJoCo shows.
"""
from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np

MEASURED = ("f", "lambda")


class _Measured:
    """A FlatSystem whose tips' forces are given symbols (MuJoCo's), everything else the flat's."""

    def __init__(self, flat, subs):
        self._flat, self._subs = flat, subs

    def expr(self, name):
        return self._subs[name] if name in self._subs else self._flat.expr(name)

    def __getattr__(self, name):
        return getattr(self._flat, name)


def measured_forces(prepared, cosim, result):
    """Overwrite result's force columns with MuJoCo's (module docstring); returns result."""
    from blindgrasp.solver.diagnostics import grasp_diagnostics

    flat, roles = prepared.flat, prepared.roles
    t_all = np.asarray(cosim.time)
    rows = np.searchsorted(t_all, np.asarray(result.time))
    tips = list(roles.tips) if roles else [n.split(".")[0] for n in cosim.columns if n.endswith(".f")]
    syms, subs, values, slips = [], {}, [], []
    for tip in tips:
        f, lam = ca.SX.sym(f"{tip}_f"), ca.SX.sym(f"{tip}_lambda")
        n = ca.vertcat(flat.expr(f"{tip}.normal[1]"), flat.expr(f"{tip}.normal[2]"))
        tg = ca.vertcat(flat.expr(f"{tip}.tangent[1]"), flat.expr(f"{tip}.tangent[2]"))
        F = f * n + lam * tg
        subs.update({f"{tip}.f": f, f"{tip}.lambda": lam, f"{tip}.force[1]": F[0], f"{tip}.force[2]": F[1]})
        syms += [f, lam]
        values += [np.asarray(cosim[f"{tip}.f"])[rows], np.asarray(cosim[f"{tip}.lambda"])[rows]]
        slips.append(np.asarray(cosim[f"{tip}.slip"])[rows])
    out = {}
    if roles:
        diag = grasp_diagnostics(_Measured(flat, subs), roles)
        out = {k: v for k, v in diag.items() if k[:-1] in ("f", "lambda", "delta_f", "delta_lambda", "friction_ratio")}
    for tip in tips:
        f, lam = subs[f"{tip}.f"], subs[f"{tip}.lambda"]
        out[f"{tip}.force[1]"], out[f"{tip}.force[2]"] = subs[f"{tip}.force[1]"], subs[f"{tip}.force[2]"]
        out[f"{tip}.friction_ratio"] = ca.if_else(f > 0, ca.fabs(lam) / f, float("nan"))
    fn = ca.Function("measured", [flat.x, flat.z, flat.p, ca.vertcat(*syms)], [ca.vertcat(*out.values())])
    cols = result.columns
    X = np.array([cols[n] for n in flat.x_names])
    Z = np.array([cols[n] for n in flat.z_names])
    N = X.shape[1]
    V = np.array(fn.map(N)(X, Z, result.p, np.array(values))).reshape(len(out), N)
    for k, name in enumerate(out):
        cols[name] = V[k]
    for k, tip in enumerate(tips):
        cols[f"{tip}.f"], cols[f"{tip}.lambda"], cols[f"{tip}.slip"] = values[2 * k], values[2 * k + 1], slips[k]
    touched = [np.flatnonzero(np.asarray(cosim[f"{tip}.f"]) > 0) for tip in tips]
    first = max(float(t_all[k[0]]) if len(k) else float(t_all[-1]) for k in touched) if len(t_all) else 0.0
    result.info["contact_from"] = first
    result.info["plant"] = "mujoco"
    return result


def slip_distance(result, tip: str) -> np.ndarray:
    """Distance the tip's material point at the contact slid along the face, int |slip| dt [m]."""
    t, s = np.asarray(result.time), np.abs(np.asarray(result[f"{tip}.slip"]))
    return np.concatenate([[0.0], np.cumsum(0.5 * (s[1:] + s[:-1]) * np.diff(t))])


def plant_figure(mono, co, path: str | Path, title: str = "", M: float | None = None) -> Path:
    """IDAS plant (monolithic) against the MuJoCo plant under the controller FMU: six panels."""
    from .plots import figure, save

    tips = list(co.info.get("tips") or [n[:-2] for n in co.columns if n.endswith(".f") and n.startswith("tip")])
    fig = figure((10, 9))
    axes = fig.subplots(3, 2, sharex=True, squeeze=False)
    ax = axes.flat
    for k, tip in enumerate(tips, start=1):
        ax[0].plot(mono.time, mono[f"f{k}"], lw=1.2, label=f"$f_{k}$ IDAS")
        ax[0].plot(co.time, co[f"f{k}"], "--", lw=1.2, label=f"$f_{k}$ MuJoCo")
        for res, style, who in ((mono, "-", "IDAS"), (co, "--", "MuJoCo")):
            ax[3].plot(res.time, res[f"friction_ratio{k}"], style, lw=1, label=f"tip {k} {who}")
        ax[4].semilogy(co.time, np.abs(co[f"{tip}.slip"]), lw=1, label=f"tip {k}")
        ax[5].plot(co.time, 1e3 * slip_distance(co, tip), lw=1, label=f"tip {k}")
    ax[0].set_title("normal forces $f_i$ [N]", fontsize=10)
    ax[1].plot(mono.time, mono["theta"], lw=1.2, label="IDAS")
    ax[1].plot(co.time, co["theta"], "--", lw=1.2, label="MuJoCo")
    ax[1].set_title(r"$\theta$ [rad]", fontsize=10)
    ax[2].plot(mono.time, mono["controller.M_hat"], lw=1.2, label="IDAS")
    ax[2].plot(co.time, co["controller.M_hat"], "--", lw=1.2, label="MuJoCo")
    if M is not None:
        ax[2].axhline(M, color="k", lw=0.6)
    ax[2].set_title(r"$\hat M$ [kg]", fontsize=10)
    ax[3].set_title(r"friction needed $|\lambda_i| / f_i$", fontsize=10)
    ax[3].set_ylim(0, 1.5)
    ax[4].set_title("|slip velocity| at the contact point (MuJoCo) [m/s]", fontsize=10)
    ax[5].set_title(r"slip distance $\int |s|\,dt$ (MuJoCo) [mm]", fontsize=10)
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    for a in axes[-1]:
        a.set_xlabel("t [s]")
    fig.suptitle(title + "\nIDAS plant (monolithic) vs MuJoCo plant under the controller FMU", fontsize=10)
    fig.subplots_adjust(left=0.08, right=0.97, bottom=0.07, top=0.9, hspace=0.35, wspace=0.25)
    return save(fig, path)
