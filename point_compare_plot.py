import csv, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
rows = list(csv.DictReader(open(sys.argv[1])))
fig, axs = plt.subplots(1, 3, figsize=(13, 4))
for ax, qs in zip(axs, (["p_z"], ["p_x", "p_y"], ["tau"])):
    for q in qs:
        for src, style in (("dem", "o"), ("model", "-")):
            for ph in ("load", "unload"):
                pts = [(float(r["density"]), float(r[q])) for r in rows if r["source"] == src and r["phase"] == ph]
                if pts:
                    ax.plot(*zip(*pts), style, ms=2, label=f"{src} {q} {ph}")
    ax.set_xlabel("density"); ax.set_ylabel("GPa"); ax.legend(fontsize=6)
fig.tight_layout(); fig.savefig(sys.argv[2], dpi=120)
