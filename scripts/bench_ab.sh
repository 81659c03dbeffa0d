#!/usr/bin/env bash
# Old against new in one run on one machine, alternating, as docs/BENCHMARKS.md's comparisons
# are made: builds two revisions of this repository (each in its own worktree and target folder
# under target/ab/, kept for the next call), then runs the same `sanso` command with each,
# old first, ROUNDS times, and prints each run's throughput rows and time per pass, then a
# summary table of particle-steps/s per engine and round, and the wall time of each run.
#
#   scripts/bench_ab.sh OLD NEW ROUNDS -- bench --case cases/levee_sudden_rise_3d.toml --sizes 30000 --steps 10
#   scripts/bench_ab.sh OLD NEW ROUNDS -- run cases/dam_break_2d.toml --backend cpu --no-pictures --out /tmp/ab
#
# OLD and NEW are anything `git rev-parse` takes (a commit, a branch, HEAD); NEW may also be
# `.`, the working tree as built in target/release. Each run's full output is kept in
# target/ab/runs/. Compare only within one call: this 2-core machine's speed varies by ±20–35 %
# between runs of the same binary.
set -euo pipefail
# A failed build inside $(binary …) must stop the script, not time a stale binary.
shopt -s inherit_errexit
if [ $# -lt 5 ] || [ "$4" != "--" ] || ! [[ "$3" =~ ^[1-9][0-9]*$ ]]; then
    echo "usage: $0 OLD NEW ROUNDS -- SANSO_ARGS...   (ROUNDS a whole number ≥ 1)" >&2
    exit 2
fi
old=$1 new=$2 rounds=$3
shift 4
root=$(git rev-parse --show-toplevel)
ab=$root/target/ab
mkdir -p "$ab/runs"

# The binary of a revision, built once.
binary() {
    local rev=$1
    if [ "$rev" = . ]; then
        (cd "$root" && cargo build --release --bin sanso >&2) || return 1
        echo "$root/target/release/sanso"
        return
    fi
    local sha
    sha=$(git -C "$root" rev-parse --short "$rev")
    local tree=$ab/tree-$sha
    if [ ! -x "$ab/bin-$sha" ]; then
        [ -d "$tree" ] || git -C "$root" worktree add --detach "$tree" "$sha" >&2 || return 1
        (cd "$tree" && CARGO_TARGET_DIR=$ab/target-$sha cargo build --release --bin sanso >&2) ||
            return 1
        cp "$ab/target-$sha/release/sanso" "$ab/bin-$sha" || return 1
    fi
    echo "$ab/bin-$sha"
}

bin_old=$(binary "$old")
bin_new=$(binary "$new")
name_old=$(git -C "$root" rev-parse --short "$old" 2>/dev/null || echo "$old")
name_new=$([ "$new" = . ] && echo "working tree" || git -C "$root" rev-parse --short "$new")
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp/sanso-xdg}
mkdir -p "$XDG_RUNTIME_DIR"

echo "# sanso $*"
echo
echo "Old: $name_old; new: $name_new; $rounds rounds, old first; $(nproc) cores, $(date -u +%F)."
summary=()
wall=()
for r in $(seq 1 "$rounds"); do
    for which in old new; do
        if [ $which = old ]; then bin=$bin_old; label=$name_old; else bin=$bin_new; label=$name_new; fi
        log=$ab/runs/$(date -u +%Y%m%d-%H%M%S)-$which-$r.txt
        t0=$(date +%s%N)
        "$bin" "$@" >"$log" 2>&1 || { echo "$label failed, see $log" >&2; exit 1; }
        wall+=("$r|$which|$((($(date +%s%N) - t0) / 1000000))")
        echo
        echo "## Round $r, $which ($label)"
        echo
        cat "$log"
        # The throughput rows of the engines' table: | engine | particles | steps | wall s | p-s/s | …
        while IFS= read -r row; do
            summary+=("$r|$which|$row")
        done < <(grep -E '^\| (gpu|cpu)' "$log" | awk -F'|' '{gsub(/ /, "", $3); gsub(/ /, "", $6); gsub(/^ +| +$/, "", $2); print $2 "|" $3 "|" $6}')
    done
done
echo
echo "## Summary: particle-steps/s"
echo
echo "| round | binary | engine | particles | particle-steps/s |"
echo "|---|---|---|---:|---:|"
for s in "${summary[@]}"; do
    IFS='|' read -r r which engine particles rate <<<"$s"
    label=$([ "$which" = old ] && echo "$name_old" || echo "$name_new")
    echo "| $r | $label | $engine | $particles | $rate |"
done
echo
echo "## Wall time of each whole command [s] (for \`run\` commands the figure to compare)"
echo
echo "| round | binary | wall s |"
echo "|---|---|---:|"
for w in "${wall[@]}"; do
    IFS='|' read -r r which ms <<<"$w"
    label=$([ "$which" = old ] && echo "$name_old" || echo "$name_new")
    printf "| %s | %s | %d.%02d |\n" "$r" "$label" $((ms / 1000)) $((ms % 1000 / 10))
done
