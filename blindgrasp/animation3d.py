"""`--animate` for a 3-D run: the pinch on matplotlib 3-D axes, as a GIF (or MP4) like the 2-D one.

Drawn from the result columns and the parameter values: each SpatialFinger's links (the sampled
joint angles through components/kinematics3d.link_frames, the same code path as the plant), each
SoftTip3D's hemisphere as three great circles in the finger tip's frame, the force each tip exerts
on the object as a line from the contact centre, and the RigidObject3D plate as a box (faces at
-l1 and +l2 along its X axis, height h along Y, depth along Z) from its x and R.

Plot axes: the base frame has y down; the plot shows (x, z, -y), a proper rotation, so that "up"
is up and the view, fixed for every frame, looks along the depth axis z from slightly above and
to the side: the plane of the 2-D model faces the viewer and a base-joint turn (q_20) shows.
"""
from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np

from blindgrasp.components import kinematics3d
from blindgrasp.solver import Prepared, Result

from .animation import VISIBLE, frame_indices, record, time_label, write_frames

VIEW = {"elev": 18.0, "azim": -68.0}        # degrees: along +z (into the page), a little from above/left
FINGER, TIP, OBJECT = "SpatialFinger", "SoftTip3D", "RigidObject3D"


def to_plot(points) -> np.ndarray:
    """Base-frame points (..., 3) -> plot coordinates (x, z, -y): up is -y (y points down)."""
    p = np.asarray(points, float)
    return np.stack([p[..., 0], p[..., 2], -p[..., 1]], axis=-1)


def _of_type(prepared: Prepared, type_name: str) -> list[str]:
    return [n for n, c in prepared.flat.components.items() if c.type_name == type_name]


def _vectors(c, name, size=3) -> np.ndarray:
    """Columns name[1..size] -> (samples, size)."""
    return np.column_stack([c[f"{name}[{j + 1}]"] for j in range(size)])


def chain_points(prepared: Prepared, result: Result, finger: str) -> np.ndarray:
    """(samples, links + 1, 3): the first joint, every further joint and the tip centre x_0 of a
    spatial finger at each sample, from kinematics3d.link_frames with the run's parameter values."""
    comp = prepared.flat.components[finger]
    q = ca.SX.sym("q", comp.n)
    frames, tip = kinematics3d.link_frames(comp.geometry, q)
    pts = prepared.flat.bind(ca.horzcat(*[p for _, p, _ in frames], tip))     # 3 x (links + 1)
    f = ca.Function("chain", [q, prepared.flat.p], [ca.vec(pts)])
    qs = _vectors(result.columns, f"{finger}.q", comp.n)
    out = np.array(f.map(len(qs))(qs.T, ca.repmat(ca.DM(result.p), 1, len(qs))))     # 3(links+1) x samples
    return out.T.reshape(len(qs), -1, 3)


def _circle(m=36):
    a = np.linspace(0, 2 * np.pi, m)
    return np.cos(a), np.sin(a)


class Pinch3D:
    """The figure and its artists; draw(k) moves them to sample k (the tests read the artists).

    links   finger -> Line3D through its joints to the tip centre (plot coordinates)
    spheres tip -> three Line3D great circles of radius r about the tip centre
    forces  tip -> Line3D from the contact centre along the force on the object
    plate   Poly3DCollection of the object's six faces, or None without a RigidObject3D
    """

    def __init__(self, prepared: Prepared, result: Result, title: str = ""):
        from matplotlib.figure import Figure
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection

        c, p = result.columns, result.p
        if not len(result.time):
            raise ValueError("nothing to animate: the run has no samples")
        self.result, self.title, self._memo = result, title, {}
        value = lambda name: float(p[prepared.flat.p_index(name)])
        self.chains = {f: chain_points(prepared, result, f) for f in _of_type(prepared, FINGER)}
        if not self.chains:
            raise ValueError("a 3-D animation needs SpatialFinger components")
        self.tip_names = _of_type(prepared, TIP)
        self.radii = {tip: value(f"{tip}.r") for tip in self.tip_names}
        objs = _of_type(prepared, OBJECT)
        self.obj = objs[0] if objs else None
        if self.obj:
            o = self.obj
            self.box = (value(f"{o}.l1"), value(f"{o}.l2"), value(f"{o}.h"), value(f"{o}.depth"))
        # the scene's extent over the whole run: fingers, and the plate's centre +- its size
        pts = [ch.reshape(-1, 3) for ch in self.chains.values()]
        if self.obj:
            size = max(self.box)
            x = _vectors(c, f"{self.obj}.x")
            pts += [x - size, x + size]
        everything = to_plot(np.concatenate(pts))
        lo, hi = everything.min(axis=0), everything.max(axis=0)
        centre, half = (lo + hi) / 2, 0.55 * max(hi - lo) + 0.01
        # the same scale on every axis; the depth (plot y) only as deep as the scene needs
        halves = np.array([half, max(0.35 * half, 0.55 * (hi[1] - lo[1]) + 0.01), half])
        f_peak = max([np.nanmax(np.abs(_vectors(c, f"{tip}.force"))) for tip in self.tip_names] + [1e-9])
        self.force_scale = 0.3 * half / f_peak          # [m/N]: the largest force a third of the view
        self.view = 2 * half                            # [m] across the view

        fig = Figure(figsize=(5.5, 5.5), dpi=80)
        ax = fig.add_subplot(projection="3d")
        fig.subplots_adjust(left=0.02, right=0.98, bottom=0.02, top=0.9)
        ax.view_init(**VIEW)
        for setter, k in ((ax.set_xlim, 0), (ax.set_ylim, 1), (ax.set_zlim, 2)):
            setter(centre[k] - halves[k], centre[k] + halves[k])
        ax.set_box_aspect(tuple(halves / half), zoom=0.95)
        ax.set_xlabel("x [m]", fontsize=8)
        ax.set_ylabel("z [m]", fontsize=8)
        ax.set_zlabel("-y [m] (up)", fontsize=8)
        ax.tick_params(labelsize=6)
        self.fig, self.ax = fig, ax
        # artists made once and moved frame by frame
        self.plate = None
        if self.obj:
            self.plate = Poly3DCollection([np.zeros((4, 3))] * 6, facecolor="0.75", edgecolor="0.3",
                                          linewidths=0.8, alpha=0.7)
            ax.add_collection3d(self.plate)
        self.links = {f: ax.plot([], [], [], "-o", color="tab:blue", lw=3, ms=4)[0] for f in self.chains}
        self.spheres = {tip: [ax.plot([], [], [], "-", color="tab:orange", lw=1)[0] for _ in range(3)]
                        for tip in self.tip_names}
        self.forces = {tip: ax.plot([], [], [], "-", color="k", lw=2)[0] for tip in self.tip_names}
        self.label = fig.text(0.5, 0.97, "", ha="center", va="top", fontsize=9)
        self.note = fig.text(0.5, 0.01, "", ha="center", color="red", fontsize=7)

    def motion(self) -> np.ndarray:
        """(samples, points, 3) of what the eye sees move, in metres: the fingers' joints and tip
        centres, the plate's centre and the ends of its X and Y axes at its size, the force lines'
        ends (relative to their contact points)."""
        moved = list(self.chains.values())
        if self.obj:
            x, R = self.vec(f"{self.obj}.x"), self.vec(f"{self.obj}.R", 9).reshape(-1, 3, 3)
            moved += [x[:, None], (x + max(self.box) * R[:, 0])[:, None], (x + max(self.box) * R[:, 1])[:, None]]
        moved += [self.force_scale * self.vec(f"{tip}.force")[:, None] for tip in self.tip_names]
        return np.concatenate(moved, axis=1)

    def vec(self, name: str, size: int = 3) -> np.ndarray:
        """The columns name[1..size] as (samples, size), stacked once."""
        if name not in self._memo:
            self._memo[name] = _vectors(self.result.columns, name, size)
        return self._memo[name]

    @property
    def moving(self) -> list:
        return [a for a in [self.plate, *self.links.values(), *(l for ls in self.spheres.values() for l in ls),
                            *self.forces.values(), self.label, self.note] if a is not None]

    def draw(self, k: int):
        """Move every artist to sample k."""
        r = self.result
        self.label.set_text(time_label(self.title, r.time[k]))
        if self.plate is not None:
            self.plate.set_verts(self._faces(k))
        for f, line in self.links.items():
            _set(line, to_plot(self.chains[f][k]))
        cx, cy = _circle()
        for tip in self.tip_names:
            centre = self.vec(f"{tip}.frame_a.r")[k]
            R = self.vec(f"{tip}.frame_a.R", 9)[k].reshape(3, 3).T      # columns X, Y, Z
            for line, (a, b) in zip(self.spheres[tip], ((0, 1), (1, 2), (2, 0))):
                ring = centre + self.radii[tip] * (np.outer(cx, R[:, a]) + np.outer(cy, R[:, b]))
                _set(line, to_plot(ring))
            at = self.vec(f"{tip}.contact")[k]
            push = -self.vec(f"{tip}.force")[k]                 # the tip's force on the object
            _set(self.forces[tip], to_plot(np.array([at, at + self.force_scale * push])))
        if r.status != "ok" and k == len(r.time) - 1:
            self.note.set_text(r.message[:70])

    def _faces(self, k):
        """The plate's six faces (4 corners each) in plot coordinates at sample k."""
        x = self.vec(f"{self.obj}.x")[k]
        R = self.vec(f"{self.obj}.R", 9)[k].reshape(3, 3).T
        l1, l2, h, d = self.box
        X, Y, Z = (-l1, l2), (-h / 2, h / 2), (-d / 2, d / 2)
        corner = lambda i, j, m: x + R @ np.array([X[i], Y[j], Z[m]])
        quads = [[(i, 0, 0), (i, 1, 0), (i, 1, 1), (i, 0, 1)] for i in (0, 1)]          # faces 1 and 2
        quads += [[(0, j, 0), (1, j, 0), (1, j, 1), (0, j, 1)] for j in (0, 1)]          # top, bottom
        quads += [[(0, 0, m), (1, 0, m), (1, 1, m), (0, 1, m)] for m in (0, 1)]          # back, front
        return [to_plot(np.array([corner(*v) for v in quad])) for quad in quads]


def _set(line, pts):
    line.set_data_3d(pts[:, 0], pts[:, 1], pts[:, 2])


def _project(artist):
    """A 3-D collection sorts and projects its polygons only when asked (Axes3D.draw does it)."""
    if hasattr(artist, "do_3d_projection") and hasattr(artist, "set_verts"):
        artist.do_3d_projection()


def animate3d(prepared: Prepared, result: Result, path: str | Path, frames: int = 60, fps: int = 15,
              title: str = "") -> Path:
    """Write the 3-D animation (GIF unless the path ends in .mp4 and ffmpeg exists); returns its path."""
    scene = Pinch3D(prepared, result, title)
    idx = frame_indices(scene.motion(), frames, result.time, resolution=VISIBLE * scene.view)
    return write_frames(record(scene.fig, scene.moving, scene.draw, idx, before_draw=_project), path, fps)
