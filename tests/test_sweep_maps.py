"""Maps of a sweep, drawn from its table alone: a 2-D map coloured by outcome with a metric's
contours, 1-D metrics with outcome bands; units on the axes, log axes where the axis is log-spaced;
`blindgrasp sweep --plot DIR` redraws them."""
from pathlib import Path

import matplotlib.pyplot as plt

from blindgrasp.cli import main
from blindgrasp.sweep import Sweep, maps

PAPER = Path(__file__).resolve().parent.parent / "scenarios" / "paper_2d.yaml"


def test_maps_from_the_table(tmp_path):
    two = tmp_path / "two.yaml"
    two.write_text(f"""name: two
extends: {PAPER}
set: {{simulation.stop_time: 0.05}}
axes:
  k: {{linked: [tip1.k, tip2.k], log: [1.0e4, 1.0e6], n: 3}}
  object.M: {{lin: [0.02, 0.06], n: 3}}
""")
    out = tmp_path / "two"
    assert main(["sweep", str(two), "-o", str(out), "-q"]) == 0
    figs = dict(maps.figures(out))
    (ax,) = [a for a in figs[out / "map_k_object_M.png"].axes if a.get_xlabel()]
    assert ax.get_xscale() == "log" and ax.get_yscale() == "linear"
    assert ax.get_xlabel() == "k [N/m2]" and ax.get_ylabel() == "object.M [kg]"
    assert "contours: min_normal_force [N]" in ax.get_title() or "settling_time [s]" in ax.get_title()
    # the colours are the outcomes of the table's rows
    colours = {tuple(c) for c in ax.collections[0].get_facecolors().round(3)}
    assert 1 <= len(colours) <= 5
    for fig in figs.values():
        plt.close(fig)
    png = out / "map_k_object_M.png"
    png.unlink()
    (out / "results.parquet").rename(out / "kept.parquet")         # --plot reads the table: none, an error
    assert main(["sweep", "--plot", str(out)]) == 2
    (out / "kept.parquet").rename(out / "results.parquet")
    assert main(["sweep", "--plot", str(out)]) == 0 and png.stat().st_size > 10_000

    one = tmp_path / "one.yaml"
    one.write_text(f"""name: one
extends: {PAPER}
set: {{simulation.stop_time: 0.05}}
axes:
  controller.f_d: {{log: [0.5, 2.0], n: 3}}
metrics: [min_normal_force, final_theta]
""")
    Sweep.load(one).run(out=tmp_path / "one")
    figs = dict(maps.figures(tmp_path / "one"))
    assert set(figs) == {tmp_path / "one" / "min_normal_force.png", tmp_path / "one" / "final_theta.png"}
    ax = figs[tmp_path / "one" / "final_theta.png"].axes[0]
    assert ax.get_xscale() == "log" and ax.get_xlabel() == "controller.f_d [N]" and ax.get_ylabel() == "final_theta [rad]"
    assert len(ax.patches) == 3                      # one outcome band per case


def test_a_variant_axis_gets_its_own_maps(tmp_path):
    """tips: soft / rigid over a 2 x 2 grid: one map per variant, each with that variant's 4 cases only
    and its name in the title (drawn together they would overlap, case on case)."""
    path = tmp_path / "v.yaml"
    path.write_text(f"""name: v
extends: {PAPER}
set: {{simulation.stop_time: 0.05}}
axes:
  tips:
    variants:
      soft: {{}}
      rigid:
        tip1: {{type: RigidTip, r: 0.010}}
        tip2: {{type: RigidTip, r: 0.020}}
  object.M: [0.02, 0.04]
  controller.f_d: [1.0, 1.5]
metrics: [min_normal_force]
""")
    out = tmp_path / "v"
    Sweep.load(path).run(out=out)
    figs = dict(maps.figures(out))
    assert set(figs) == {out / "map_object_M_controller_f_d_soft.png", out / "map_object_M_controller_f_d_rigid.png"}
    for name, fig in figs.items():
        (ax,) = [a for a in fig.axes if a.get_xlabel()]
        assert len(ax.collections[0].get_offsets()) == 4
        assert ("tips = rigid" in ax.get_title()) == name.name.endswith("_rigid.png")
        plt.close(fig)
