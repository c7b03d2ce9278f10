"""`--animate`: the pinch as a GIF (Pillow, shipped with matplotlib) or an MP4 (when ffmpeg exists).

Drawn from the result columns and the parameter values: each finger's links (joint angles through
the chain geometry, y down), each tip's hemisphere flattened where it presses into the object's face
(the deformation dx), the object's two faces, and the force each tip exerts on the object as an arrow.
"""
from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import numpy as np

from blindgrasp.errors import ScenarioWarning
from blindgrasp.solver import Prepared, Result
from blindgrasp.solver.files import atomic_path


def _value(prepared: Prepared, p, name):
    return float(p[prepared.flat.p_index(name)])


def _fingers(prepared, result):
    """finger -> array (samples, joints + 1, 2) of joint centres and the tip centre."""
    c, p, out = result.columns, result.p, {}
    for name in result.info.get("fingers", []):
        comp = prepared.flat.components[name]
        n = comp.n
        lengths = np.array([_value(prepared, p, f"{name}.lengths[{k + 1}]") for k in range(n)])
        base = np.array([_value(prepared, p, f"{name}.base[{k + 1}]") for k in range(2)])
        q = np.column_stack([c[f"{name}.q[{k + 1}]"] for k in range(n)])
        phi = comp.geometry.handedness * np.cumsum(q, axis=1)
        steps = lengths * np.stack([np.sin(phi), np.cos(phi)], axis=-1).transpose(2, 0, 1)  # r_Y(phi)
        pts = np.cumsum(steps, axis=2).transpose(1, 2, 0) + base
        out[name] = np.concatenate([np.broadcast_to(base, (len(q), 1, 2)), pts], axis=1)
    return out


def _tip_outline(centre, r, surface, normal, m=40):
    """The hemisphere outline, points inside the object projected onto its face (the flattening)."""
    a = np.linspace(0, 2 * np.pi, m)
    pts = centre + r * np.column_stack([np.cos(a), np.sin(a)])
    depth = (pts - surface) @ normal           # < 0: inside the object
    return pts - np.minimum(depth, 0)[:, None] * normal


def animate(prepared: Prepared, result: Result, path: str | Path, frames: int = 60, fps: int = 15,
            title: str = "") -> Path:
    """Write the animation (GIF unless the path ends in .mp4 and ffmpeg exists); returns its path."""
    from matplotlib.figure import Figure

    c, t = result.columns, result.time
    if not len(t):
        raise ValueError("nothing to animate: the run has no samples")
    fingers = _fingers(prepared, result)
    tips = result.info.get("tips", [])
    obj = [n for n, comp in prepared.flat.components.items() if comp.type_name == "RigidObject2D"]
    faces = ("surface1", "surface2")
    extent = {s: _value(prepared, result.p, prepared.flat.components[obj[0]].face_extent(s)[0].name)
              for s in faces} if obj else {}                  # h, or the face's own h1 / h2
    radii = {tip: _value(prepared, result.p, f"{tip}.r") for tip in tips}
    vec = lambda name, k: np.array([c[f"{name}[1]"][k], c[f"{name}[2]"][k]])
    f_peak = max([np.nanmax(np.abs(c[f"{tip}.f"])) for tip in tips] + [1e-9])

    everything = np.concatenate([pts.reshape(-1, 2) for pts in fingers.values()] or [np.zeros((1, 2))])
    lo, hi = everything.min(axis=0), everything.max(axis=0)
    pad = 0.25 * max(hi - lo) + 0.02
    fig = Figure(figsize=(5, 5), dpi=80)
    ax = fig.subplots()
    fig.subplots_adjust(left=0.16, right=0.97, bottom=0.1, top=0.9)
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(hi[1] + pad, lo[1] - pad)                  # y points down (gravity)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m] (down)")
    # artists made once and moved frame by frame (redrawing the axes costs ten times more)
    body = ax.fill([0], [0], color="0.8", ec="0.3", lw=1)[0] if obj else None
    links = {name: ax.plot([], [], "-o", color="tab:blue", lw=3, ms=4)[0] for name in fingers}
    pads = {tip: ax.fill([0], [0], color="tab:orange", alpha=0.6, ec="tab:red", lw=1)[0] for tip in tips}
    arrows = ax.quiver(np.zeros(len(tips)), np.zeros(len(tips)), np.zeros(len(tips)), np.zeros(len(tips)),
                       angles="xy", scale_units="xy", scale=f_peak / (0.3 * pad), width=0.006, zorder=5) \
        if tips else None
    label = ax.set_title("", fontsize=9)
    # what the eye sees move, in metres: the links, the object's faces and the force arrows' heads
    moved = list(fingers.values())
    moved += [np.stack([c[f"{obj[0]}.{s}.r[{j}]"] for j in (1, 2)], axis=-1)[:, None] for s in faces] if obj else []
    moved += [np.stack([c[f"{tip}.force[{j}]"] for j in (1, 2)], axis=-1)[:, None] * 0.3 * pad / f_peak
              for tip in tips]
    view = max(hi - lo) + 2 * pad
    idx = frame_indices(np.concatenate(moved, axis=1), frames, t, resolution=VISIBLE * view)
    note = ax.text(0.5, 0.02, "", transform=ax.transAxes, ha="center", color="red", fontsize=7)

    def draw(k):
        label.set_text(time_label(title, t[k]))
        if body is not None:
            corners = []
            for s in faces:
                centre, phi = vec(f"{obj[0]}.{s}.r", k), c[f"{obj[0]}.{s}.phi"][k]
                along = np.array([np.sin(phi), np.cos(phi)])                  # r_Y: along the face
                corners.append([centre - extent[s] / 2 * along, centre + extent[s] / 2 * along])
            (a1, b1), (a2, b2) = corners
            body.set_xy(np.array([a1, b1, a2, b2]) if np.dot(b1 - a1, b2 - a2) < 0 else np.array([a1, b1, b2, a2]))
        for name, line in links.items():
            line.set_data(fingers[name][k, :, 0], fingers[name][k, :, 1])
        at, force = [], []
        for tip in tips:
            centre, normal = vec(f"{tip}.frame_a.r", k), vec(f"{tip}.normal", k)
            pads[tip].set_xy(_tip_outline(centre, radii[tip], vec(f"{tip}.frame_b.r", k), normal))
            at.append(vec(f"{tip}.contact", k))
            force.append(-vec(f"{tip}.force", k))                   # the tip's force on the object
        if arrows is not None:
            arrows.set_offsets(np.array(at))
            arrows.set_UVC(*np.array(force).T)
        if result.status != "ok" and k == idx[-1]:
            note.set_text(result.message[:70])

    moving = [a for a in [body, *links.values(), *pads.values(), arrows, label, note] if a is not None]
    return write_frames(record(fig, moving, draw, idx), path, fps)


FLOOR = 0.25      # the share of the frames spread evenly in time, so slow stretches still get some
VISIBLE = 1 / 100  # the ruler of the arc length: this share of the view (4 px of a 400 px frame)


def arc_length(path, resolution: float = 0.0) -> np.ndarray:
    """The distance travelled up to each sample by a path of poses (samples, points, dims), or
    (samples, coordinates) for a single point: each step is the largest displacement of a point,
    measured with a ruler of length `resolution` (a step counts once some point has moved that far
    from where the last counted step left it), so jitter smaller than the ruler (a plate rocking by
    a fraction of a pixel for a hundred seconds) adds nothing and a real move counts in full."""
    p = np.nan_to_num(np.asarray(path, float))
    p = p.reshape(len(p), -1, p.shape[-1]) if p.ndim > 2 else p.reshape(len(p), 1, -1)
    if resolution <= 0:
        steps = np.linalg.norm(np.diff(p, axis=0), axis=2).max(axis=1, initial=0.0)
        return np.concatenate([[0.0], np.cumsum(steps)])
    s, ref, done = np.zeros(len(p)), p[0], 0.0
    for k in range(1, len(p)):
        d = float(np.linalg.norm(p[k] - ref, axis=1).max(initial=0.0))
        if d >= resolution:
            done, ref = done + d, p[k]
        s[k] = done
    return s


def frame_indices(path, frames: int, time=None, floor: float = FLOOR, resolution: float = 0.0) -> np.ndarray:
    """min(frames, samples) sample indices, strictly increasing, the first and the last included,
    dense where the picture moves fast: evenly spaced in

        u = (1 - floor) s / s_end + floor (t - t_0) / (t_end - t_0),

    s the arc length of `path` (arc_length: the drawn points in metres, what the eye sees move,
    measured with a ruler of `resolution`), t the sample times (default: the sample numbers). A
    stretch holding a share a of the arc length and a share b of the time gets about
    ((1 - floor) a + floor b) of the frames: the transient, where the forces load and the tips
    switch, most of them; a still path (s_end = 0) is sampled evenly in time."""
    path = np.asarray(path, float)
    n = len(path)
    if n == 0:
        raise ValueError("no samples to take frames from")
    if not 0 <= floor <= 1:
        raise ValueError(f"floor = {floor:g}: the share of frames spread evenly in time is between 0 and 1")
    m = min(max(2, frames), n)
    if m == 1:
        return np.zeros(1, int)
    s = arc_length(path, resolution)
    t = np.arange(n, dtype=float) if time is None else np.asarray(time, float)
    tau = (t - t[0]) / (t[-1] - t[0]) if t[-1] > t[0] else np.linspace(0.0, 1.0, n)
    u = floor * tau + (1 - floor) * (s / s[-1] if s[-1] > 0 else tau)
    targets = np.linspace(0.0, 1.0, m)
    above = np.clip(np.searchsorted(u, targets), 1, n - 1)            # u[above - 1] < target <= u[above]
    idx = np.where(u[above] - targets <= targets - u[above - 1], above, above - 1)    # the nearer sample
    idx[0], idx[-1] = 0, n - 1
    for j in range(1, m):                     # strictly increasing, and room for the frames after
        idx[j] = max(idx[j], idx[j - 1] + 1)
    for j in range(m - 2, -1, -1):
        idx[j] = min(idx[j], idx[j + 1] - 1)
    return idx


def time_label(title: str, t: float) -> str:
    """A frame's label: the title over the time (the frames are not evenly spaced in time)."""
    return f"{title}\nt = {t:.3f} s" if title else f"t = {t:.3f} s"


def record(fig, moving, draw, idx, before_draw=None) -> list[np.ndarray]:
    """RGB frames: draw(k) moves the artists for sample k. Blitting: the axes (ticks, labels) are
    drawn once; each frame restores them and draws only the moving artists (redrawing the axes
    costs ten times more). before_draw(artist), if given, runs before each artist is drawn."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    for a in moving:
        a.set_animated(True)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    shots = []
    for k in idx:
        draw(k)
        canvas.restore_region(background)
        for a in moving:
            if before_draw is not None:
                before_draw(a)
            fig.draw_artist(a)
        shots.append(np.asarray(canvas.buffer_rgba())[..., :3].copy())
    return shots


def write_frames(shots, path: Path, fps: int) -> Path:
    """The frames as a GIF, or an MP4 when the path ends in .mp4 and ffmpeg exists; atomic."""
    path = Path(path)
    if path.suffix == ".mp4" and shutil.which("ffmpeg") is None:
        path = path.with_suffix(".gif")
        warnings.warn(f"--animate mp4 needs ffmpeg, which is not on PATH: wrote {path.name} (a GIF) instead",
                      ScenarioWarning, stacklevel=2)
    with atomic_path(path) as tmp:
        (_mp4 if path.suffix == ".mp4" else _gif)(shots, tmp, fps)
    return path


def _gif(shots, path, fps):
    """Frames -> GIF with one palette (from the last frame, which shows everything), looping."""
    from PIL import Image
    images = [Image.fromarray(s) for s in shots]
    palette = images[-1].quantize(colors=64)
    frames = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=int(1000 / fps), loop=0)


def _mp4(shots, path, fps):
    """Frames -> H.264 MP4 through ffmpeg's stdin (raw RGB)."""
    import subprocess
    h, w, _ = shots[0].shape
    cmd = ["ffmpeg", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}",
           "-r", str(fps), "-i", "-", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-pix_fmt", "yuv420p",
           "-f", "mp4", str(path)]
    subprocess.run(cmd, input=b"".join(s.tobytes() for s in shots), check=True)
