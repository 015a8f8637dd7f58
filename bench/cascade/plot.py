#!/usr/bin/env python3
"""Plots dtt-bench-cascade's --json output as an SVG: ms per VGA frame against templates.

Usage: bench/cascade/plot.py out.json docs/figures/scale-ms.svg  (standard library only)
"""
import json
import sys

rows = json.load(open(sys.argv[1]))["rows"]
series = [("exhaustive LINE-2D", "exhaustive_ms_1thread", "#1f77b4"),
          ("DTT-OPT (cascades + calibrated)", "dtt_opt_ms_1thread", "#d62728"),
          ("cascades alone", "cascades_ms_1thread", "#ff7f0e")]
W, H, L, B, R, T = 640, 400, 60, 50, 20, 30
xmax = max(r["templates"] for r in rows)
ymax = max(max(r[k] for r in rows) for _, k, _ in series) * 1.1
X = lambda v: L + (W - L - R) * v / xmax
Y = lambda v: H - B - (H - B - T) * v / ymax
out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="12">',
       f'<rect width="{W}" height="{H}" fill="white"/>',
       f'<text x="{W / 2}" y="18" text-anchor="middle">ms per VGA frame, one thread (dtt-bench-cascade)</text>']
for i in range(6):
    v = ymax * i / 5
    out.append(f'<line x1="{L}" y1="{Y(v):.1f}" x2="{W - R}" y2="{Y(v):.1f}" stroke="#ddd"/>')
    out.append(f'<text x="{L - 6}" y="{Y(v) + 4:.1f}" text-anchor="end">{v:.0f}</text>')
for r in rows:
    out.append(f'<text x="{X(r["templates"]):.1f}" y="{H - B + 16}" text-anchor="middle">{r["templates"]}</text>')
out.append(f'<text x="{W / 2}" y="{H - 12}" text-anchor="middle">templates</text>')
out.append(f'<line x1="{L}" y1="{Y(33):.1f}" x2="{W - R}" y2="{Y(33):.1f}" stroke="#2ca02c" stroke-dasharray="5,4"/>')
out.append(f'<text x="{W - R}" y="{Y(33) - 4:.1f}" text-anchor="end" fill="#2ca02c">target 33 ms (30 fps)</text>')
for n, (name, key, colour) in enumerate(series):
    pts = " ".join(f"{X(r['templates']):.1f},{Y(r[key]):.1f}" for r in rows)
    out.append(f'<polyline points="{pts}" fill="none" stroke="{colour}" stroke-width="2"/>')
    out.append(f'<text x="{L + 10}" y="{T + 16 + 16 * n}" fill="{colour}">{name}</text>')
out.append("</svg>")
open(sys.argv[2], "w").write("\n".join(out) + "\n")
