#!/usr/bin/env python3
"""PNG plots of a `nanopress press` run.

usage: plot_press.py <output_dir>/<name>

Reads <name>.csv (curves) and <name>_maxload_field.csv / <name>_field.csv (quadrature-point
fields) and writes
  <name>_pressure_density.png  punch (die) or applied (isostatic) pressure against mean density
  <name>_density_field.png     density field at maximum load and after unloading (r-z section,
                               or the quadrature points of a 3D part seen from the side)
  <name>_ejection.png          die pushed out (Eject by = push): the ejection pressure (bottom
                               punch force / bore area) and the part's radial wall force against
                               the bottom punch's travel
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.tri as mtri  # noqa: E402


def read(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {k: [r[k] for r in rows] for k in rows[0]} if rows else {}


def main(base):
    c = read(base + ".csv")
    rho = [float(v) for v in c["density"]]
    phase = c["phase"]
    die = any(float(v) != 0 for v in c["top_force"])
    key = "punch_pressure" if die else ("applied_pressure" if any(float(v) != 0 for v in c["applied_pressure"]) else "p_z")
    P = [float(v) for v in c[key]]
    fig, ax = plt.subplots(figsize=(5, 4))
    for ph, style in (("load", "-o"), ("unload", "-s"), ("eject", "-^")):
        idx = [i for i, p in enumerate(phase) if p == ph]
        if idx:
            ax.plot([rho[i] for i in idx], [P[i] for i in idx], style, ms=3, label=ph)
    if die:
        ax.plot(rho, [float(c["bottom_force"][i]) / float(c["top_force"][i]) * P[i] if float(c["top_force"][i]) else 0
                      for i in range(len(rho))], ":", label="bottom punch")
    ax.set_xlabel("mean relative density")
    ax.set_ylabel({"punch_pressure": "top punch pressure [GPa]", "applied_pressure": "applied pressure [GPa]",
                   "p_z": "p_z [GPa]"}[key])
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(base + "_pressure_density.png", dpi=120)
    plt.close(fig)

    ejection(c, base)

    fields = []
    for suffix, title in (("_maxload_field.csv", "at maximum load"), ("_field.csv", "final")):
        try:
            f = read(base + suffix)
        except FileNotFoundError:
            continue
        if f:
            fields.append((f, title))
    if not fields:
        return
    fig, axes = plt.subplots(1, len(fields), figsize=(4.5 * len(fields), 4), squeeze=False)
    for ax, (f, title) in zip(axes[0], fields):
        x = [float(v) for v in f["x"]]
        y = [float(v) for v in f["y"]]
        z = [float(v) for v in f["z"]]
        d = [float(v) for v in f["density"]]
        if any(abs(v) > 0 for v in z):  # 3D: side view (x against z)
            sc = ax.scatter(x, z, c=d, s=4, cmap="viridis")
            ax.set_xlabel("x")
            ax.set_ylabel("z")
        else:
            tri = mtri.Triangulation(x, y)
            sc = ax.tricontourf(tri, d, levels=20, cmap="viridis")
            ax.set_xlabel("r")
            ax.set_ylabel("z")
        ax.set_aspect("equal")
        ax.set_title("density " + title)
        fig.colorbar(sc, ax=ax)
    fig.tight_layout()
    fig.savefig(base + "_density_field.png", dpi=120)
    plt.close(fig)


def ejection(c, base):
    """The push-out's force curve, where the bottom punch moved while ejecting."""
    phase = c["phase"]
    idx = [i for i, p in enumerate(phase) if p == "eject"]
    if not idx or idx[0] == 0:
        return
    travel = [float(c["bottom_displacement"][i]) for i in idx]
    if not travel[-1] > float(c["bottom_displacement"][idx[0] - 1]):
        return  # released by the opening wall: no ejection force
    loads = [i for i, p in enumerate(phase) if p == "load"]
    bore = 3.141592653589793 * float(c["radius"][loads[-1]]) ** 2 if loads else 1.0
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.plot(travel, [float(c["bottom_force"][i]) / bore for i in idx], "-^", ms=3, label="ejection (bottom punch)")
    ax.set_xlabel("bottom punch travel [length unit of the scene]")
    ax.set_ylabel("ejection pressure [GPa]")
    ax2 = ax.twinx()
    ax2.plot(travel, [float(c["wall_force_r"][i]) for i in idx], ":", color="gray", label="radial wall force")
    ax2.set_ylabel("radial wall force [GPa x length unit^2]", color="gray")
    ax.legend(loc="upper right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(base + "_ejection.png", dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
