#!/bin/bash
# Runs a libFuzzer target of mimic's loaders (tests/fuzz/fuzz_TARGET.cc).
#
#   tests/fuzz/run.sh TARGET SECONDS   fuzz for SECONDS over its corpora; prints
#                                      the executions and the findings
#   tests/fuzz/run.sh --replay TARGET  run each seed and regression input once
#                                      (ctest's fuzz.TARGET; seconds)
#   tests/fuzz/run.sh --list           the targets
#
# TARGET: camera model init scenario mesh robot command.
# MIMIC_FUZZ_BIN: the fuzzers' folder (default: ../build-fuzz/bin beside the
# source tree, as the README's build command makes it). MIMIC_FUZZ_WORK: where
# a run keeps its new corpus, its log and its findings (default /tmp/mimic-fuzz).
# A finding (crash-*, timeout-*, oom-*, leak-*) goes to WORK/TARGET/findings/;
# copy it into tests/fuzz/regressions/TARGET/ and keep it there once fixed.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
repo=$(cd "$here/../.." && pwd)
bin=${MIMIC_FUZZ_BIN:-$repo/../build-fuzz/bin}
work=${MIMIC_FUZZ_WORK:-/tmp/mimic-fuzz}
targets="camera model init scenario mesh robot command"
# Every finding is one: a hang past 10 s, 2 GB resident or one allocation over
# 2 GB (malloc_limit_mb defaults to rss_limit_mb).
limits=(-timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=2048)
# Leaks inside the libraries that mimic cannot free (see the file).
export LSAN_OPTIONS="suppressions=$here/lsan.supp${LSAN_OPTIONS:+:$LSAN_OPTIONS}"

usage() {
  sed -n '2,16p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//' >&2
  exit 2
}

# The seeds that live in data/ (and assimp's samples), too large or too many to
# copy into tests/fuzz/corpus/: listed here, copied into WORK/TARGET/seeds.
bundled_seeds() {
  local d=$repo/data a=/usr/share/assimp/models
  case $1 in
    camera) ls "$d"/cameras/*.yaml "$d"/cameras/*.yml ;;
    model) ls "$d"/models/*.yaml ;;
    init) ;;
    scenario)
      # Not the ones with a background video: each load decodes the whole clip.
      grep -L background_video "$d"/scenarios/*.yaml ;;
    mesh)
      find "$a/PLY" "$a/OBJ" "$a/STL" "$a/OFF" -maxdepth 1 -type f -size -16k \
        ! -name '*.jpg' ! -name '*.mtl' ! -name '*.txt'
      for f in cube_triangulate.dae cube_tristrips.dae ConcavePolygon.dae cube_emptyTags.dae \
        cameras.dae; do
        echo "$a/Collada/$f"
      done ;;
    robot) echo "$d/robots/mini_arm.urdf"; echo "$d/robots/r2/r2.urdf.xml" ;;
    command) ;;
  esac 2>/dev/null || true
}

prepare() {
  local target=$1
  [[ " $targets " == *" $target "* ]] || { echo "run.sh: unknown target '$target' ($targets)" >&2; exit 2; }
  fuzzer=$bin/fuzz_$target
  [[ -x $fuzzer ]] || { echo "run.sh: no $fuzzer: build with -DMIMIC_FUZZ=ON (README)" >&2; exit 2; }
  dir=$work/$target
  mkdir -p "$dir/seeds" "$dir/corpus" "$dir/findings"
  local f
  while read -r f; do
    if [[ -n $f && -f $f ]]; then cp -f "$f" "$dir/seeds/"; fi
  done < <(bundled_seeds "$target")
  corpora=("$dir/seeds")
  for f in "$here/corpus/$target" "$here/regressions/$target"; do
    if [[ -d $f ]]; then corpora+=("$f"); fi
  done
}

case ${1:-} in
  --list) echo "$targets"; exit 0 ;;
  --replay)
    [[ $# -eq 2 ]] || usage
    prepare "$2"
    mapfile -t inputs < <(find "${corpora[@]}" -type f | sort)
    echo "fuzz_$2: replaying ${#inputs[@]} inputs (${corpora[*]})"
    # Each input once; the first crash, hang or sanitizer report fails.
    if ! "$fuzzer" "${limits[@]}" -artifact_prefix="$dir/findings/" "${inputs[@]}" \
      > "$dir/replay.log" 2>&1; then
      tail -n 40 "$dir/replay.log"
      exit 1
    fi
    echo "fuzz_$2: all ${#inputs[@]} inputs pass"
    exit 0
    ;;
  ""|-h|--help) usage ;;
esac

[[ $# -eq 2 && $2 =~ ^[0-9]+$ ]] || usage
target=$1
seconds=$2
prepare "$target"
log=$dir/fuzz-$(date +%Y%m%d-%H%M%S).log
before=$(ls "$dir/findings" | wc -l)
echo "fuzz_$target: ${seconds} s over ${corpora[*]} (new inputs: $dir/corpus; log: $log)"
status=0
# One job; the new corpus first (libFuzzer adds to the first folder only).
nice -n 19 "$fuzzer" "${limits[@]}" -max_total_time="$seconds" -print_final_stats=1 \
  -artifact_prefix="$dir/findings/" "$dir/corpus" "${corpora[@]}" > "$log" 2>&1 || status=$?
executions=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
if [[ -z $executions ]]; then  # it stopped at a finding: its last status line
  executions=$(grep -o '^#[0-9]*' "$log" | tail -n 1 | tr -d '#')
fi
coverage=$(grep -o 'cov: [0-9]*' "$log" | tail -n 1 | cut -d' ' -f2)
echo "fuzz_$target: executions ${executions:-0}, coverage ${coverage:-?} edges," \
  "corpus $(ls "$dir/corpus" | wc -l) new inputs, exit $status"
after=$(ls "$dir/findings" | wc -l)
if [[ $status -ne 0 || $after -gt $before ]]; then
  echo "fuzz_$target: FINDINGS:"
  # The inputs libFuzzer wrote (one already in findings/ is rewritten in place, so
  # counting the folder's files would miss it).
  sed -n 's/^.*Test unit written to \(.*\)$/  \1/p' "$log"
  grep -m 3 -E '^(==[0-9]+==ERROR|FINDING|SUMMARY|.*runtime error)' "$log" | sed 's/^/  /' || true
  exit 1
fi
echo "fuzz_$target: no findings"
