#!/usr/bin/env python3
"""Plot sanso output frames: OUT/frames/NNNNNN/<field>.npy -> one PNG per frame.

examples:
  python3 scripts/plot_frames.py OUT p              # writes OUT/plots/p_NNNNNN.png
  python3 scripts/plot_frames.py OUT phase --show   # shows the last frame
  python3 scripts/plot_frames.py OUT speed --vmin 0 --vmax 2
Fields: any <field>.npy with one value per particle (p, rho, phase, ...), plus
speed (|v|) and vx / vy / vz (components of v). 3-D runs are drawn as an
x-versus-last-axis projection. Times come from OUT/run.json when present.
"""
import argparse, json, sys
from pathlib import Path
try:
    import numpy as np
except ImportError:
    sys.exit("plot_frames.py needs numpy: pip install numpy matplotlib")

PHASES = (("wall", "#5c5c5c"), ("water", "#1f61d6"), ("air", "#c4ecf6"), ("soil", "#8b572a"))

def load_field(frame, field):
    if field == "speed" or field in ("vx", "vy", "vz"):
        v = np.load(frame / "v.npy")
        return np.linalg.norm(v, axis=1) if field == "speed" else v[:, "xyz".index(field[1])]
    return np.load(frame / f"{field}.npy").reshape(-1)

def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out", type=Path, help="sanso output folder (holds frames/ and run.json)")
    ap.add_argument("field", nargs="?", default="p", help="field to colour by (default: p)")
    ap.add_argument("--dest", type=Path, help="folder for the PNGs (default: OUT/plots)")
    ap.add_argument("--show", action="store_true", help="show the last frame instead of writing PNGs")
    ap.add_argument("--vmin", type=float, help="colour range minimum (default: per frame)")
    ap.add_argument("--vmax", type=float, help="colour range maximum (default: per frame)")
    ap.add_argument("--size", type=float, default=2.0, help="marker size in points^2 (default: 2)")
    args = ap.parse_args()
    try:
        import matplotlib
        if not args.show:
            matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.colors import ListedColormap
        from mpl_toolkits.axes_grid1 import make_axes_locatable
    except ImportError:
        sys.exit("plot_frames.py needs matplotlib: pip install matplotlib")
    root = args.out / "frames"
    frames = sorted(d for d in root.iterdir() if d.is_dir() and d.name.isdigit()) if root.is_dir() else []
    if not frames:
        sys.exit(f"no frames found in {root}")
    meta = {}
    if (args.out / "run.json").is_file():
        meta = {int(f["index"]): f for f in json.loads((args.out / "run.json").read_text()).get("frames", [])}
    dest = args.dest or args.out / "plots"
    if not args.show:
        dest.mkdir(parents=True, exist_ok=True)
    phase = args.field == "phase"
    for frame in frames[-1:] if args.show else frames:
        x = np.load(frame / "x.npy")
        c = load_field(frame, args.field)
        span = np.ptp(x[:, [0, -1]], axis=0) if len(x) else np.ones(2)
        aspect = span[1] / span[0] if span[0] > 0 else 1.0
        fig, ax = plt.subplots(figsize=(10, float(np.clip(8 * aspect + 1.5, 3, 12))))
        ax.set_aspect("equal")
        cax = make_axes_locatable(ax).append_axes("right", size="2.5%", pad=0.1)
        style = dict(vmin=-0.5, vmax=3.5, cmap=ListedColormap([col for _, col in PHASES])) if phase \
            else dict(vmin=args.vmin, vmax=args.vmax, cmap="viridis")
        sc = ax.scatter(x[:, 0], x[:, -1], c=c, s=args.size, linewidths=0, **style)
        bar = fig.colorbar(sc, cax=cax, ticks=range(4) if phase else None, label=args.field)
        if phase:
            bar.ax.set_yticklabels([name for name, _ in PHASES])
        ax.set(xlabel="x [m]", ylabel="vertical [m]")
        info = meta.get(int(frame.name))
        when = f"t = {info['time']:.4f} s (step {info.get('step', '?')})" if info else f"frame {frame.name}"
        ax.set_title(f"{args.out.resolve().name}   {args.field}   {when}")
        if args.show:
            plt.show()
        else:
            png = dest / f"{args.field}_{frame.name}.png"
            fig.savefig(png, dpi=120, bbox_inches="tight")
            print(png)
        plt.close(fig)

if __name__ == "__main__":
    main()
