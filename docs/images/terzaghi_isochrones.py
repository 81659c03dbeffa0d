"""Draws docs/images/terzaghi_isochrones.png from a run of cases/consolidation_1d.toml:
   cargo run --release -- run cases/consolidation_1d.toml --backend cpu --out /tmp/consolidation
   python3 docs/images/terzaghi_isochrones.py /tmp/consolidation
Needs numpy and pillow. Dots: the pore water's excess pressure u (water inside the layer);
lines: Terzaghi's u0 sin(πζ/D) exp(−π² T_v) at T_v = 0.05, 0.2, 0.5 (frames 1, 4, 10)."""
import math, sys
import numpy as np
from PIL import Image, ImageDraw

run = sys.argv[1]
z0, d, u0 = 0.05, 0.4, 1e4
W, H, m = 640, 480, 60
img = Image.new("RGB", (W, H), "white")
g = ImageDraw.Draw(img)
px = lambda u: m + (W - 2 * m) * u / u0          # u [Pa] → x
py = lambda zeta: H - m - (H - 2 * m) * zeta / d  # ζ [m] → y
g.rectangle([m, m, W - m, H - m], outline="black")
for k in range(6):
    g.text((px(k * u0 / 5) - 10, H - m + 6), f"{k * u0 / 5 / 1e3:.0f}", fill="black")
    g.text((m - 30, py(k * d / 5) - 6), f"{k * d / 5:.2f}", fill="black")
g.text((W / 2 - 80, H - 30), "excess pore pressure u [kPa]", fill="black")
g.text((10, 20), "height above the lower drained face, zeta [m]; Terzaghi, double drainage", fill="black")
colours = {1: (200, 30, 30), 4: (30, 120, 30), 10: (30, 30, 200)}
for frame, tv in [(1, 0.05), (4, 0.2), (10, 0.5)]:
    c = colours[frame]
    pts = [(px(u0 * math.sin(math.pi * s / d) * math.exp(-math.pi**2 * tv)), py(s))
           for s in np.linspace(0, d, 200)]
    g.line(pts, fill=c, width=2)
    f = f"{run}/frames/{frame:06d}/"
    x, p, ph = np.load(f + "x.npy"), np.load(f + "p.npy"), np.load(f + "phase.npy")
    for xi, pi, ki in zip(x, p, ph):
        zeta = xi[1] - z0
        if ki == 1 and 0 < zeta < d:
            X, Y = px(pi), py(zeta)
            g.ellipse([X - 2, Y - 2, X + 2, Y + 2], outline=c)
    g.text((px(u0 * math.exp(-math.pi**2 * tv)) + 6, py(d / 2) - 14), f"T_v = {tv}", fill=c)
img.save("docs/images/terzaghi_isochrones.png")
