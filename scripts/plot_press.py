#!/usr/bin/env python3
"""PNG plots of a `nanopress press` run.

usage: plot_press.py <output_dir>/<name>

Reads <name>.csv (curves) and <name>_maxload_field.csv / <name>_field.csv (quadrature-point
fields) and writes
  <name>_pressure_density.png  punch (die) or applied (isostatic) pressure against mean density
  <name>_density_field.png     density field at maximum load and after unloading (r-z section,
                               or the quadrature points of a 3D part seen from the side)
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


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
