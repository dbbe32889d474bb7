#!/usr/bin/env python3
"""Turns scripts/one-factor.sh's CSV into docs/ONE_FACTOR.md's tables and an SVG heat map.

    python3 scripts/one-factor-report.py out/one-factor/one-factor.csv docs/img/one_factor.svg
Prints the Markdown tables; writes the figure (log10 of ss e_s RMS relative to the ideal bench).
"""
import csv, math, sys

rows = list(csv.DictReader(open(sys.argv[1])))
effects = []
for r in rows:
    if r["effect"] not in effects:
        effects.append(r["effect"])
ctrls = ["PD", "CCC", "RSCR", "ARSCR"]
val = {(r["effect"], r["reference"], r["controller"]): r for r in rows}

def fmt(v):
    v = float(v)
    return f"{v:.0f}" if v >= 100 else f"{v:.1f}" if v >= 10 else f"{v:.2f}"

for ref in ["S1", "S2"]:
    print(f"\n### {ref}: steady e_s RMS / e_x RMS (µm), status when not ok\n")
    print("| effect alone | " + " | ".join(ctrls) + " |")
    print("|---|" + "---:|" * len(ctrls))
    for e in effects:
        cells = []
        for c in ctrls:
            r = val.get((e, ref, c))
            if r is None or not r["ss_es_rms_um"]:
                cells.append("failed")
                continue
            s = f"{fmt(r['ss_es_rms_um'])} / {fmt(r['ss_ex_rms_um'])}"
            if r["status"] != "ok":
                s += f" ({r['status']})"
            cells.append(s)
        print(f"| {e} | " + " | ".join(cells) + " |")

# Heat map: log10(e_s RMS / e_s RMS on the ideal bench), columns = (ref, controller).
cols = [(ref, c) for ref in ["S1", "S2"] for c in ctrls]
cw, ch, left, top = 70, 22, 110, 40
W, H = left + cw * len(cols) + 20, top + ch * len(effects) + 60
out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="DejaVu Sans, sans-serif" font-size="11">',
       f'<text x="{W/2}" y="16" text-anchor="middle" font-size="13">steady e_s RMS, each effect alone, relative to the ideal bench (log scale)</text>']
for j, (ref, c) in enumerate(cols):
    out.append(f'<text x="{left + cw*j + cw/2}" y="{top-6}" text-anchor="middle">{ref} {c}</text>')
for i, e in enumerate(effects):
    y = top + ch * i
    out.append(f'<text x="{left-6}" y="{y+15}" text-anchor="end">{e}</text>')
    for j, (ref, c) in enumerate(cols):
        r, b = val.get((e, ref, c)), val.get(("none", ref, c))
        x = left + cw * j
        if r is None or b is None or not r["ss_es_rms_um"]:
            out.append(f'<rect x="{x}" y="{y}" width="{cw-2}" height="{ch-2}" fill="#888"/>')
            continue
        q = float(r["ss_es_rms_um"]) / float(b["ss_es_rms_um"])
        z = max(-1.0, min(2.0, math.log10(q)))
        if z >= 0:
            k = z / 2.0
            col = (255, int(255 * (1 - k)), int(255 * (1 - k)))
        else:
            k = -z
            col = (int(255 * (1 - k)), int(255 * (1 - k)), 255)
        out.append(f'<rect x="{x}" y="{y}" width="{cw-2}" height="{ch-2}" fill="rgb{col}"/>')
        out.append(f'<text x="{x+cw/2-1}" y="{y+15}" text-anchor="middle">×{q:.2g}</text>')
out.append(f'<text x="{left}" y="{H-20}">white: unchanged · red: worse (×100 = full red) · blue: better · cells show e_s RMS / ideal</text>')
out.append("</svg>")
open(sys.argv[2], "w").write("\n".join(out))
