#!/usr/bin/env python3
"""Figures of docs/calibration.md in the style of the paper's Figs. 3-10, from the CSV tables
that `nanopress calibrate --figures DIR` writes to DIR/tables/. Plotting stays out of C++.

    python3 scripts/calibration_figures.py DIR        # writes DIR/fig3_bulk_modulus.png ... fig10_omega.png
"""
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def num(r, k):
    v = r[k]
    return float("nan") if v in ("", "nan") else float(v)


def by_process(rows):
    out = {}
    for r in rows:
        out.setdefault(r["process"], []).append(r)
    return out


def main(d):
    t = os.path.join(d, "tables")
    procs = by_process(read(os.path.join(t, "processes.csv")))
    points = read(os.path.join(t, "points.csv"))
    levels = read(os.path.join(t, "levels.csv"))
    kfit = read(os.path.join(t, "k_fit.csv"))
    pa = read(os.path.join(t, "pa_table.csv"))
    names = sorted(procs)

    # Fig. 3: K(rho) from the probe, with Eq. (12) fitted and the paper's
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for n in names:
        rs = procs[n]
        ls = "-" if rs[0]["in_K_fit"] == "1" else "--"
        ax.plot([num(r, "density") for r in rs], [num(r, "K_probe") for r in rs], ls, lw=0.8, label=n)
    ax.plot([num(r, "density") for r in kfit], [num(r, "K_fit") for r in kfit], "k:", lw=2, label="Eq. (12), ours")
    ax.plot([num(r, "density") for r in kfit], [num(r, "K_paper") for r in kfit], "r:", lw=1.5, label="Eq. (12), paper")
    ax.set_xlabel("density ρ"); ax.set_ylabel("K_p [GPa]"); ax.set_yscale("log"); ax.legend(fontsize=7)
    ax.set_title("Fig. 3: compression modulus (Eq. 9); dashed: Oy extension, not fitted", fontsize=9)
    fig.tight_layout(); fig.savefig(os.path.join(d, "fig3_bulk_modulus.png"), dpi=110); plt.close(fig)

    # Fig. 4: Poisson's ratio
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for n in names:
        rs = [r for r in procs[n] if num(r, "density") > 0.4]
        for comp, ls in (("nu_x", "-"), ("nu_y", "--")):
            ys = [num(r, comp) for r in rs]
            if any(not math.isnan(y) for y in ys):
                ax.plot([num(r, "density") for r in rs], ys, ls, lw=0.8, label=f"{n} {comp}")
    ax.set_ylim(-0.2, 0.5); ax.set_xlabel("density ρ"); ax.set_ylabel("ν_p"); ax.legend(fontsize=6, ncol=2)
    ax.set_title("Fig. 4: Poisson's ratio by Eq. (11)", fontsize=9)
    fig.tight_layout(); fig.savefig(os.path.join(d, "fig4_poisson.png"), dpi=110); plt.close(fig)

    # Fig. 5: drho_ela(p)
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for n in names:
        rs = procs[n]
        ax.plot([num(r, "p") for r in rs], [num(r, "drho_ela") for r in rs], lw=1, label=n)
    ax.set_xlabel("p [GPa]"); ax.set_ylabel("Δρ_ela"); ax.legend(fontsize=7)
    ax.set_title("Fig. 5: elastic part of the density increment, Eq. (13)", fontsize=9)
    fig.tight_layout(); fig.savefig(os.path.join(d, "fig5_elastic_density.png"), dpi=110); plt.close(fig)

    # Fig. 6: rho and rho_plast against p_z; inset-like second panel against 1/sqrt(p_z)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4.2))
    for n in names:
        rs = [r for r in procs[n] if num(r, "p_z") > 1e-3]
        l, = a1.plot([num(r, "p_z") for r in rs], [num(r, "rho_plast") for r in rs], lw=1, label=n)
        a1.plot([num(r, "p_z") for r in rs], [num(r, "density") for r in rs], "--", lw=0.7, color=l.get_color())
        hi = [r for r in rs if num(r, "p_z") >= 1.0]
        a2.plot([1 / math.sqrt(num(r, "p_z")) for r in hi], [num(r, "rho_plast") for r in hi], lw=1, label=n)
    a1.set_xscale("log"); a1.set_xlabel("p_z = p_max [GPa]"); a1.set_ylabel("ρ (dashed), ρ_plast (solid)")
    a1.legend(fontsize=7); a1.set_title("Fig. 6: density and its plastic part", fontsize=9)
    a2.set_xlabel("1/√p_max [GPa^-1/2]"); a2.set_ylabel("ρ_plast"); a2.set_xlim(left=0)
    a2.set_title("ρ_plast = ρ∞ − k_ρ/√p_max: ρ∞ at the axis", fontsize=9)
    fig.tight_layout(); fig.savefig(os.path.join(d, "fig6_rho_plast.png"), dpi=110); plt.close(fig)

    # Fig. 7: tau(p) curves, level points, iso-lines of Eq. (14) with the laws
    def shape(x, k):
        # phi(x; k) = (1 - x) E(k (x - 1)) / E(-k), E(z) = (e^z - 1)/z: Eq. (14)'s 1 - x at k = 0
        # (yield.apex_steepness, docs/material.md)
        E = lambda z: 1.0 if abs(z) < 1e-12 else math.expm1(z) / z
        return max(0.0, (1 - x) * E(k * (x - 1)) / E(-k))

    def isoline(lv):
        pa_, t1, t2 = num(lv, "p_a"), num(lv, "tau1_law"), num(lv, "tau2_law")
        k = num(lv, "apex_k") if "apex_k" in lv else 0.0
        ps = [pa_ * (i / 200.0) for i in range(201)]
        return ps, [pa_ * (t1 + t2 * p / pa_) * math.sqrt(shape(p / pa_, k)) for p in ps]

    def fig7(ax):
        for n in names:
            rs = procs[n]
            ax.plot([num(r, "p") for r in rs], [num(r, "tau") for r in rs], lw=0.8, label=n)
        for lv in levels:
            ps, ts = isoline(lv)
            ax.plot(ps, ts, "k:", lw=0.8)
        for q in points:
            ax.errorbar(num(q, "p"), num(q, "tau"),
                        yerr=[[max(0, num(q, "tau") - num(q, "tau_lo"))], [max(0, num(q, "tau_hi") - num(q, "tau"))]]
                        if not math.isnan(num(q, "tau_lo")) else None, fmt="o", ms=3, color="k", lw=0.6)
        top = max(num(lv, "p_a") for lv in levels)
        ax.set_xlim(0, 1.15 * top); ax.set_ylim(0, None)
        ax.set_xlabel("p [GPa]"); ax.set_ylabel("τ [GPa]")

    fig, ax = plt.subplots(figsize=(6.5, 5))
    fig7(ax); ax.legend(fontsize=7)
    ax.set_title("Fig. 7: compaction curves, ρ_plast levels (bootstrap intervals), Eq. (14)", fontsize=9)
    fig.tight_layout(); fig.savefig(os.path.join(d, "fig7_yield_surface.png"), dpi=110); plt.close(fig)

    # Fig. 8: p_y against p_y^(ass) for the three-rate processes
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for n in names:
        rs = [r for r in procs[n] if not math.isnan(num(r, "p_y_coaxial")) and num(r, "density") > 0.45]
        if not rs:
            continue
        l, = ax.plot([num(r, "density") for r in rs], [num(r, "p_y") for r in rs], lw=1, label=f"{n}: p_y")
        ax.plot([num(r, "density") for r in rs], [num(r, "p_y_coaxial") for r in rs], "--", lw=1, color=l.get_color(),
                label=f"{n}: p_y(ass), Eq. (16)")
    ax.set_xlabel("density ρ"); ax.set_ylabel("p_y [GPa]"); ax.legend(fontsize=7)
    ax.set_title("Fig. 8: coaxiality check", fontsize=9)
    fig.tight_layout(); fig.savefig(os.path.join(d, "fig8_coaxiality.png"), dpi=110); plt.close(fig)

    # Fig. 9: normal (dashed) and plastic strain direction (solid) at the intersections of two levels
    fig, ax = plt.subplots(figsize=(6.5, 5))
    fig7(ax)
    lv_all = sorted({num(q, "rho_plast") for q in points})
    show = {lv_all[len(lv_all) // 3], lv_all[-1]} if len(lv_all) > 1 else set(lv_all)
    scale = 0.12 * max(num(lv, "p_a") for lv in levels)
    for q in points:
        if num(q, "rho_plast") not in show or q["has_flow"] != "1":
            continue
        x, y = num(q, "p"), num(q, "tau")
        ax.annotate("", xy=(x + scale * num(q, "n_p"), y + scale * num(q, "n_t")), xytext=(x, y),
                    arrowprops=dict(arrowstyle="->", ls="--", color="b", lw=0.8))
        ax.annotate("", xy=(x + scale * num(q, "v_e"), y + scale * num(q, "v_g")), xytext=(x, y),
                    arrowprops=dict(arrowstyle="->", color="r", lw=1.0))
    ax.set_title("Fig. 9: ∇Φ (blue, dashed) and (e^p, γ^p) (red) at ρ_plast = "
                 + ", ".join(f"{v:g}" for v in sorted(show)), fontsize=9)
    fig.tight_layout(); fig.savefig(os.path.join(d, "fig9_flow_directions.png"), dpi=110); plt.close(fig)

    # Fig. 10: omega(tau_p) with Eq. (22), ours and the paper's
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for lv in lv_all:
        qs = [q for q in points if num(q, "rho_plast") == lv and q["has_flow"] == "1"]
        if not qs:
            continue
        ax.errorbar([num(q, "tau_p") for q in qs], [num(q, "omega") for q in qs],
                    yerr=[[max(0, num(q, "omega") - num(q, "omega_lo")) if not math.isnan(num(q, "omega_lo")) else 0 for q in qs],
                          [max(0, num(q, "omega_hi") - num(q, "omega")) if not math.isnan(num(q, "omega_hi")) else 0 for q in qs]],
                    fmt="o", ms=3, lw=0.6, label=f"ρ_plast = {lv:g}")
    coef = {r["name"]: r for r in read(os.path.join(t, "coefficients.csv"))}
    w1, w2 = num(coef["omega1"], "value"), num(coef["omega2"], "value")
    xs = [i / 50.0 for i in range(0, 51)]
    ax.plot(xs, [w1 - w2 * x for x in xs], "k-", lw=1.2, label=f"ours: ω = {w1:.2f} − {w2:.2f} τ_p")
    ax.plot(xs, [0.9 - 1.0 * x for x in xs], "r--", lw=1.2, label="paper: ω = 0.9 − 1.0 τ_p")
    ax.set_xlabel("τ_p = dτ/dp"); ax.set_ylabel("ω"); ax.legend(fontsize=7)
    ax.set_title("Fig. 10: flow-rule weight by Eq. (21)", fontsize=9)
    fig.tight_layout(); fig.savefig(os.path.join(d, "fig10_omega.png"), dpi=110); plt.close(fig)

    # the p_a table itself, beside its 1:1 curve
    fig, ax = plt.subplots(figsize=(6, 4.5))
    if "1:1" in procs:
        rs = [r for r in procs["1:1"] if num(r, "p") > 0]
        ax.plot([num(r, "rho_plast") for r in rs], [num(r, "p") for r in rs], lw=0.8, label="1:1 loading (ρ_plast, p)")
    ax.plot([num(r, "rho_plast") for r in pa], [num(r, "p_a_GPa") for r in pa], "o", ms=3, label="p_a table")
    ax.set_yscale("log"); ax.set_xlabel("ρ_plast"); ax.set_ylabel("p_a [GPa]"); ax.legend(fontsize=7)
    fig.tight_layout(); fig.savefig(os.path.join(d, "fig_pa_table.png"), dpi=110); plt.close(fig)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
