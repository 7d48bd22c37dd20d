"""The taxiing task's report: failure rate per design (mean ± s.e. over trials), a paired
comparison with the baseline on the same episodes, a figure and a page.

    python3 taxi/report.py OUT RUN_DIR...    (each RUN_DIR an evaluate.py result)
"""

import html
import json
import math
import os
import sys

import numpy as np


def design_name(s):
    if s.get("design") == "perfect perception":
        return "perfect perception"
    lam = s["lambda"]
    risk_loss = f" (λ = {lam:g})" if lam > 0 else ""
    if s["data"] == "uniform":
        return f"risk loss{risk_loss}" if lam > 0 else "baseline"
    return f"both{risk_loss}" if lam > 0 else "risk data"


def sign_test(saved, lost):
    """Exact two-sided binomial test of saved vs lost discordant pairs."""
    n = saved + lost
    if n == 0:
        return 1.0
    k = min(saved, lost)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0**n
    return min(1.0, 2.0 * tail)


def sign_flip(diffs):
    """Exact encounter-stratified sign-flip test: the statistic is Σ_e d_e (d_e: baseline
    failures − design failures of episode e, summed over trials); under the null each
    episode's d_e flips sign with probability ½."""
    d = [int(x) for x in diffs if x != 0]
    total = sum(d)
    dist = {0: 1.0}
    for x in d:
        nxt = {}
        for v, p in dist.items():
            for s in (x, -x):
                nxt[v + s] = nxt.get(v + s, 0.0) + 0.5 * p
        dist = nxt
    return min(1.0, sum(p for v, p in dist.items() if abs(v) >= abs(total) - 1e-9))


def main(out, runs):
    rows = []
    for r in runs:
        with open(os.path.join(r, "summary.json")) as f:
            s = json.load(f)
        failed = np.loadtxt(os.path.join(r, "episodes.csv"), delimiter=",", skiprows=1, usecols=1)
        rows.append((s, np.atleast_1d(failed).astype(int)))
    reference = [(s, f) for s, f in rows if s.get("design") == "perfect perception"]
    models = [(s, f) for s, f in rows if s.get("design") != "perfect perception"]
    # baseline, risk loss, risk data, both (the paper's order), each λ ascending
    def rank(s):
        return (2 * (s["data"] != "uniform") + (s["lambda"] > 0), s["lambda"])

    order = []
    for s, _ in sorted(models, key=lambda m: rank(m[0])):
        if design_name(s) not in order:
            order.append(design_name(s))
    by = {name: sorted([(s, f) for s, f in models if design_name(s) == name], key=lambda x: x[0]["seed"]) for name in order}
    base = {s["seed"]: f for s, f in by["baseline"]}
    designs, paired = [], []
    for name in order:
        trials = by[name]
        rates = np.array([f.mean() for _, f in trials])
        se = rates.std(ddof=1) / math.sqrt(len(rates)) if len(rates) > 1 else float("nan")
        row = {
            "design": name, "trials": len(trials), "episodes": int(len(trials[0][1])),
            "failure_rate_mean": rates.mean(), "failure_rate_se": se,
            "mean_abs_error_p_m": np.mean([s["mean_abs_error_p"] for s, _ in trials]),
            "saved_vs_baseline": "", "lost_vs_baseline": "", "sign_flip_p": "",
        }
        if name != "baseline":
            diffs = np.zeros(len(trials[0][1]), int)
            saved_all = lost_all = 0
            for s, f in trials:
                b = base[s["seed"]]
                saved, lost = int(((b == 1) & (f == 0)).sum()), int(((b == 0) & (f == 1)).sum())
                saved_all, lost_all = saved_all + saved, lost_all + lost
                diffs += b - f
                paired.append({"design": name, "seed": s["seed"], "saved": saved, "lost": lost,
                               "p": sign_test(saved, lost), "test": "exact sign test (one trial)"})
            p = sign_flip(diffs)
            paired.append({"design": name, "seed": "all", "saved": saved_all, "lost": lost_all,
                           "p": p, "test": "encounter-stratified sign flip (trials share episodes)"})
            row.update(saved_vs_baseline=saved_all, lost_vs_baseline=lost_all, sign_flip_p=p)
        designs.append(row)
    write_csv(os.path.join(out, "designs.csv"), designs)
    write_csv(os.path.join(out, "paired.csv"), paired)
    refs = [{"reference": "perfect perception", "episodes": int(len(f)), "failure_rate": float(f.mean())} for _, f in reference]
    write_csv(os.path.join(out, "references.csv"), refs)
    write_svg(os.path.join(out, "failures.svg"), designs, refs)
    write_page(out, designs, paired, refs, models)


def write_csv(path, rows):
    if not rows:
        return
    keys = list(rows[0].keys())
    with open(path, "w") as f:
        f.write(",".join(keys) + "\n")
        for r in rows:
            f.write(",".join(fmt(r[k]) for k in keys) + "\n")


def fmt(v):
    if isinstance(v, (float, np.floating)):
        return "NaN" if math.isnan(v) else repr(float(v))
    s = str(v)
    return f'"{s}"' if "," in s else s


def write_svg(path, designs, refs):
    w, h, left, bottom, top = 640, 360, 70, 90, 30
    bars = [(d["design"], d["failure_rate_mean"], d["failure_rate_se"]) for d in designs]
    bars += [(r["reference"], r["failure_rate"], float("nan")) for r in refs]
    ymax = max(0.05, max(v + (0 if math.isnan(e) else e) for _, v, e in bars) * 1.25)
    bw = (w - left - 20) / len(bars)
    y = lambda v: top + (h - top - bottom) * (1 - v / ymax)
    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="DejaVu Sans, sans-serif" font-size="12">',
             f'<text x="{w/2}" y="18" text-anchor="middle" font-size="14">Closed-loop failure rate per design (mean ± s.e. over trials)</text>',
             f'<line x1="{left}" y1="{y(0)}" x2="{w-20}" y2="{y(0)}" stroke="black"/>',
             f'<line x1="{left}" y1="{top}" x2="{left}" y2="{y(0)}" stroke="black"/>']
    for k in range(5):
        v = ymax * k / 4
        parts.append(f'<text x="{left-6}" y="{y(v)+4}" text-anchor="end">{v:.3f}</text>')
    colors = ["#4e79a7", "#f28e2b", "#59a14f", "#e15759", "#76b7b2", "#edc948", "#9c9c9c"]
    for i, (name, v, e) in enumerate(bars):
        x0 = left + i * bw + bw * 0.15
        color = "#9c9c9c" if name == "perfect perception" else colors[i % len(colors)]
        parts.append(f'<rect x="{x0:.1f}" y="{y(v):.1f}" width="{bw*0.7:.1f}" height="{y(0)-y(v):.1f}" fill="{color}"/>')
        if not math.isnan(e):
            xc = x0 + bw * 0.35
            parts.append(f'<line x1="{xc:.1f}" y1="{y(v+e):.1f}" x2="{xc:.1f}" y2="{y(max(0, v-e)):.1f}" stroke="black"/>')
        parts.append(f'<text x="{x0 + bw*0.35:.1f}" y="{y(v)-4:.1f}" text-anchor="middle">{v:.3f}</text>')
        parts.append(f'<text x="{x0 + bw*0.35:.1f}" y="{y(0)+16}" text-anchor="middle">{html.escape(name)}</text>')
    parts.append(f'<text x="16" y="{(top + y(0))/2}" transform="rotate(-90 16 {(top + y(0))/2})" text-anchor="middle">episodes off the runway</text>')
    parts.append("</svg>")
    with open(path, "w") as f:
        f.write("\n".join(parts) + "\n")


def write_page(out, designs, paired, refs, models):
    base = designs[0]
    lines = ["# Runway taxiing: risk-driven design of a camera-based estimator", ""]
    s0 = models[0][0]
    lines.append(
        f"Each design trains one estimator per trial ({len(set(s['seed'] for s, _ in models))} trials) on {s0['images']} images "
        f"for {s0['epochs']} epochs, then flies {base['episodes']} episodes of closed-loop taxiing; every model meets the "
        "same starts, gusts and sensor noise. The risk function is the CVaR "
        f"(α = {s0['alpha']:g}) of the cost of the taxiing MDP, solved by `risk.mdp_solve` from the files `taxi/mdp.py` writes.")
    lines += ["", "| design | trials | failure rate | s.e. | mean abs. error of p̂ (m) | vs baseline: saved / lost | stratified sign-flip p |",
              "|---|---:|---:|---:|---:|---:|---:|"]
    for d in designs:
        vs = "" if d["design"] == "baseline" else f"{d['saved_vs_baseline']} / {d['lost_vs_baseline']}"
        p = "" if d["design"] == "baseline" else f"{d['sign_flip_p']:.3g}"
        lines.append(f"| {d['design']} | {d['trials']} | {d['failure_rate_mean']:.4f} | {d['failure_rate_se']:.4f} | {d['mean_abs_error_p_m']:.2f} | {vs} | {p} |")
    for r in refs:
        lines.append(f"| {r['reference']} (reference) | — | {r['failure_rate']:.4f} | — | 0 | | |")
    lines += ["", "![failure rate per design](failures.svg)", ""]
    verdict = []
    for d in designs[1:]:
        change = d["failure_rate_mean"] - base["failure_rate_mean"]
        rel = change / base["failure_rate_mean"] if base["failure_rate_mean"] > 0 else float("nan")
        sig = "significant" if d["sign_flip_p"] < 0.05 else "not significant"
        verdict.append(f"- **{d['design']}**: {change:+.4f} ({rel:+.0%}) against the baseline, {sig} at 5 % (p = {d['sign_flip_p']:.3g}, {d['saved_vs_baseline']} episodes saved, {d['lost_vs_baseline']} lost).")
    lines += ["## What it shows", ""] + verdict + ["",
              "The pooled test treats the episode as the unit: trials fly the same episodes, so their discordant pairs are not independent "
              "(`paired.csv` also has the exact sign test of each trial).", "",
              "Produced by `pipe run pipelines/taxi.yaml` (or its quick form); the numbers above are read from `designs.csv`, "
              "`paired.csv` and `references.csv` beside this page, each computed from the `evaluate` results' `episodes.csv`."]
    md = "\n".join(lines) + "\n"
    with open(os.path.join(out, "README.md"), "w") as f:
        f.write(md)
    body = []
    in_table = False
    for line in lines:
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            if set("".join(cells)) <= set("-:"):
                continue
            tag = "th" if not in_table else "td"
            if not in_table:
                body.append("<table>")
                in_table = True
            body.append("<tr>" + "".join(f"<{tag}>{html.escape(c)}</{tag}>" for c in cells) + "</tr>")
            continue
        if in_table:
            body.append("</table>")
            in_table = False
        if line.startswith("# "):
            body.append(f"<h1>{html.escape(line[2:])}</h1>")
        elif line.startswith("## "):
            body.append(f"<h2>{html.escape(line[3:])}</h2>")
        elif line.startswith("!["):
            body.append('<p><img src="failures.svg" alt="failure rate per design"></p>')
        elif line.startswith("- "):
            body.append(f"<p>{html.escape(line[2:]).replace('**', '')}</p>")
        elif line:
            body.append(f"<p>{html.escape(line)}</p>")
    if in_table:
        body.append("</table>")
    page = ("<!doctype html><html><head><meta charset=\"utf-8\"><title>Runway taxiing</title><style>"
            "body{font-family:sans-serif;max-width:1000px;margin:2em auto}table{border-collapse:collapse}"
            "td,th{border:1px solid #ccc;padding:4px 8px}td:not(:first-child){text-align:right}</style></head><body>"
            + "\n".join(body) + "</body></html>\n")
    with open(os.path.join(out, "index.html"), "w") as f:
        f.write(page)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:])
