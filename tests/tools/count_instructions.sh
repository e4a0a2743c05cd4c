#!/usr/bin/env bash
# The instructions one render executes, for each of one or more cumulus binaries, counted by
# valgrind's cachegrind: a cost that repeats to ~1e-5 between runs, where wall and CPU times on a
# shared machine wander by +-30 %. It counts instructions, not time: a change that only moves
# memory traffic (cache misses) shows up in `cumulus bench` and not here. See README,
# "Performance".
#
#   tests/tools/count_instructions.sh [--scene SCENE.json] BIN [BIN...]
#
# Every binary renders the same scene (default: the default scene) to a PNG in a temporary
# directory. Mesa compiles the shaders for the CPU that valgrind presents, which differs from the
# real one: each binary first renders once uncounted into its own shader cache, then once counted.
# The cloud tables come from CUMULUS_CACHE_DIR (set it to a warm cache, or the first binary's
# uncounted render computes them, for a minute or so).
# Needs valgrind (apt-get install valgrind). A render runs ~50 x slower under it: ~1 min each.
set -euo pipefail

scene=()
if [[ "${1:-}" == "--scene" ]]; then
  [[ $# -ge 2 ]] || { echo "usage: $0 [--scene SCENE.json] BIN [BIN...]" >&2; exit 2; }
  scene=("$2")
  shift 2
fi
if [[ $# -lt 1 ]]; then
  echo "usage: $0 [--scene SCENE.json] BIN [BIN...]" >&2
  exit 2
fi
command -v valgrind > /dev/null || { echo "$0: valgrind is not installed (apt-get install valgrind)" >&2; exit 1; }
for bin in "$@"; do
  [[ -x "$bin" ]] || { echo "$0: '$bin' is not an executable" >&2; exit 2; }
done

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# One render of binary $1 (the n-th) under cachegrind, its counts written to $2.
render_counted() {
  valgrind --tool=cachegrind --cache-sim=no --cachegrind-out-file="$2" "$1" render "${scene[@]}" \
    -o "$work/image-$n" --format png --quiet > "$work/log-$n" 2>&1 ||
    { echo "$0: '$1' failed under valgrind:" >&2; tail -20 "$work/log-$n" >&2; exit 1; }
}

first=""
n=0
for bin in "$@"; do
  n=$((n + 1))
  export MESA_SHADER_CACHE_DIR="$work/shaders-$n"
  render_counted "$bin" "$work/warm-$n.out"
  render_counted "$bin" "$work/count-$n.out"
  total=$(awk '/^summary:/ {print $2}' "$work/count-$n.out")
  if [[ -z "$first" ]]; then
    first=$total
    printf '%-40s %14d instructions\n' "$bin" "$total"
  else
    printf '%-40s %14d instructions  %+.2f %% against the first\n' "$bin" "$total" \
      "$(awk -v a="$total" -v b="$first" 'BEGIN {print 100 * (a - b) / b}')"
  fi
done
