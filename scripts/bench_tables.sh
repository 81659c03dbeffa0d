#!/usr/bin/env bash
# The current figures of docs/BENCHMARKS.md, regenerated: runs every command of its "Current
# figures" section with the binary of this checkout and writes one markdown file named by the
# commit, so that a table is redone, not edited, when the code changes.
#
#   cargo build --release && scripts/bench_tables.sh           # -> docs/bench/<commit>.md
#   SANSO_BIN=path/to/sanso scripts/bench_tables.sh OUT.md
#
# About 15 minutes on the 2-core developer machine (lavapipe is most of it). On a machine with a
# hardware GPU the same commands measure it (the adapter line says which ran). Old-against-new
# comparisons are scripts/bench_ab.sh's.
set -euo pipefail
root=$(git rev-parse --show-toplevel)
# Paths given by the caller are the caller's; the default ones the repository's.
BIN=$(realpath "${SANSO_BIN:-$root/target/release/sanso}")
out=$(realpath -m "${1:-$root/docs/bench/$(git -C "$root" rev-parse --short HEAD).md}")
cd "$root"
commit=$(git rev-parse --short HEAD)
changes=$(git status --porcelain --untracked-files=no)
dirty=$([ -n "$changes" ] && echo " (with uncommitted changes)" || true)
mkdir -p "$(dirname "$out")"
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp/sanso-xdg}
mkdir -p "$XDG_RUNTIME_DIR"

{
    echo "# Benchmark figures at $commit$dirty"
    echo
    echo "Written by \`scripts/bench_tables.sh\` on $(date -u +%F): $(nproc) cores of"
    echo "$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'),"
    echo "$(free -g | awk '/Mem:/ {print $2}') GiB. Adapters (\`sanso adapters\`):"
    echo
    echo '```'
    "$BIN" adapters 2>&1 || true
    echo '```'
} >"$out"

# One command: its line, then what it prints on stdout (the tables); progress goes to stderr.
bench() {
    echo "running: sanso $*" >&2
    {
        echo
        echo "## \`sanso $*\`"
        echo
        "$BIN" "$@"
    } >>"$out"
}

# The water-only 3-D dam break as bundled, at two sizes.
bench bench --sizes 30000,100000 --steps 10
# The peer's kernels and h on our dam breaks (docs/BENCHMARKS.md "Against DualSPHysics").
bench bench --dim 2 --sizes 20000 --steps 30 --h-over-spacing 1.4142136 --kernel wendland_c2
bench bench --sizes 20000 --steps 10 --h-over-spacing 1.7320508 --kernel cubic_spline
# Soil alone, and soil and water together.
bench bench --dim 3 --soil --sizes 30000 --steps 10
bench bench --dim 3 --coupled --sizes 20000 --steps 10
# The 3-D levee and the sudden-rise levee (the 2-D section the 3-D reach copies), with their rooflines.
bench bench --case cases/levee_sudden_rise_3d.toml --sizes 30000,100000 --steps 10 --roofline
bench bench --case cases/levee_sudden_rise_2d.toml --sizes 5000 --steps 100 --roofline
echo "figures in $out" >&2
