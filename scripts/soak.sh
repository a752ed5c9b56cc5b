#!/usr/bin/env bash
# `make soak`: the test suite N times in a row (default 10) on one fresh clone of this repository's HEAD while a
# second process keeps one core busy, as on a busy CI machine. Prints `N of N runs passed` and exits 1 if any
# run failed; each run's output is kept in <work dir>/run<i>.log.
#
#   SOAK_RUNS   number of runs (default 10)
#   SOAK_DIR    work folder (default: a new /tmp/flexjoint-soak.XXXXXX); the clone is <work dir>/repo
#   SOAK_ARGS   extra pytest arguments (PYTEST_ARGS of `make test`)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
runs="${SOAK_RUNS:-10}"
work="${SOAK_DIR:-$(mktemp -d /tmp/flexjoint-soak.XXXXXX)}"
mkdir -p "$work"
rm -rf "$work/repo"
git clone -q "$root" "$work/repo"
echo "[soak] $runs runs of make test in $work/repo ($(git -C "$work/repo" rev-parse --short HEAD)), one core kept busy"

# the busy process: one core at 100 % for the whole soak, stopped on exit whatever happens
python3 -c 'while True: pass' &
busy=$!
trap 'kill "$busy" 2>/dev/null || true' EXIT

passed=0
for i in $(seq 1 "$runs"); do
  start=$(date +%s)
  if (cd "$work/repo" && make test PYTEST_ARGS="-q -p no:cacheprovider ${SOAK_ARGS:-}") >"$work/run$i.log" 2>&1; then
    passed=$((passed + 1))
    result=passed
  else
    result="FAILED ($(grep -E '^(FAILED|ERROR) ' "$work/run$i.log" | head -n 3 | tr '\n' ';'))"
  fi
  echo "[soak] run $i: $result in $(( $(date +%s) - start )) s ($(tail -n 1 "$work/run$i.log"))"
done
echo "$passed of $runs runs passed"
[ "$passed" = "$runs" ]
