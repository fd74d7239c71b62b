#!/usr/bin/env bash
# Configure, build and run the libFuzzer targets. See docs/fuzzing.md.
#
#   fuzz/run.sh SECONDS [TARGET...]     TARGET: trial_csv, specimen_yaml, indentation_yaml, results_report (default: all)
#
# Environment (all optional):
#   BUILD_DIR   build directory (default: <repo>/build-fuzz)
#   MAX_LEN     libFuzzer -max_len in bytes (default 65536)
#   FUZZ_ARGS   extra libFuzzer flags, e.g. "-jobs=2" or "-seed=1"
#   TESSERA_FUZZ_STRICT=1   also abort on undocumented exception types and
#                           (trial_csv) broken result invariants
#   TESSERA_FUZZ_YAML_CPP_SOURCE_DIR   yaml-cpp source tree to build
#                                      instrumented (default: system library)
#
# For each target prints the libFuzzer "Done N runs" figure and whether it
# crashed; exits 1 if any target crashed (or timed out / ran out of memory /
# leaked), 2 on usage or build errors. Artifacts (crash-*, timeout-*, oom-*,
# leak-*) go to $BUILD_DIR/fuzz-artifacts/<target>/; inputs the fuzzer finds
# go to $BUILD_DIR/fuzz-corpus/<target>/ (the seeds in fuzz/corpus/ are only read).
set -u -o pipefail

usage() { echo "usage: $0 SECONDS [trial_csv|specimen_yaml|indentation_yaml|results_report ...]" >&2; exit 2; }
[ $# -ge 1 ] || usage
SECONDS_PER_TARGET=$1; shift
[[ "$SECONDS_PER_TARGET" =~ ^[0-9]+$ ]] && [ "$SECONDS_PER_TARGET" -gt 0 ] || usage
TARGETS=("$@")
[ ${#TARGETS[@]} -gt 0 ] || TARGETS=(trial_csv specimen_yaml indentation_yaml results_report)
for t in "${TARGETS[@]}"; do
  case "$t" in trial_csv|specimen_yaml|indentation_yaml|results_report) ;; *) echo "unknown target '$t'" >&2; usage ;; esac
done

FUZZ_DIR=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
REPO=$(dirname "$FUZZ_DIR")
BUILD_DIR=${BUILD_DIR:-$REPO/build-fuzz}
MAX_LEN=${MAX_LEN:-65536}
CXX_COMPILER=${CXX:-clang++}
case "$(basename "$CXX_COMPILER")" in clang++*) ;; *) CXX_COMPILER=clang++ ;; esac

command -v "$CXX_COMPILER" >/dev/null || {
  echo "$CXX_COMPILER not found: apt-get install -y clang libclang-rt-14-dev" >&2; exit 2; }

echo "== configure + build ($BUILD_DIR)"
cmake_args=(-S "$REPO" -B "$BUILD_DIR" -G Ninja -DCMAKE_CXX_COMPILER="$CXX_COMPILER" -DTESSERA_FUZZ=ON)
if [ -n "${TESSERA_FUZZ_YAML_CPP_SOURCE_DIR:-}" ]; then
  cmake_args+=(-DTESSERA_FUZZ_YAML_CPP_SOURCE_DIR="$TESSERA_FUZZ_YAML_CPP_SOURCE_DIR")
fi
mkdir -p "$BUILD_DIR"
cmake "${cmake_args[@]}" >"$BUILD_DIR/fuzz-configure.log" 2>&1 || {
  cat "$BUILD_DIR/fuzz-configure.log" >&2; echo "configure failed" >&2; exit 2; }
build_targets=()
for t in "${TARGETS[@]}"; do build_targets+=(--target "fuzz_$t"); done
cmake --build "$BUILD_DIR" "${build_targets[@]}" || { echo "build failed" >&2; exit 2; }

# An existing base_dir for the YAML target, holding (empty) files under the
# names the seeds use, so the "file exists" paths are reachable too.
BASE_DIR=$BUILD_DIR/fuzz-base
mkdir -p "$BASE_DIR"
: >"$BASE_DIR/meniscus.stl"; : >"$BASE_DIR/trial.csv"; : >"$BASE_DIR/manifest.json"
export TESSERA_FUZZ_BASE_DIR=$BASE_DIR

status=0
summary=()
for t in "${TARGETS[@]}"; do
  bin=$BUILD_DIR/fuzz/fuzz_$t
  work=$BUILD_DIR/fuzz-corpus/$t
  art=$BUILD_DIR/fuzz-artifacts/$t
  log=$BUILD_DIR/fuzz-$t.log
  mkdir -p "$work" "$art"
  dict=()
  [ -f "$FUZZ_DIR/$t.dict" ] && dict=(-dict="$FUZZ_DIR/$t.dict")
  before=$(ls "$art" 2>/dev/null | wc -l)
  echo "== fuzz_$t for ${SECONDS_PER_TARGET}s (log: $log)"
  # -timeout: one input taking > 10 s is a hang; -rss_limit_mb: > 2 GB is an OOM.
  # shellcheck disable=SC2086
  "$bin" -max_total_time="$SECONDS_PER_TARGET" -max_len="$MAX_LEN" -timeout=10 \
    -rss_limit_mb=2048 -print_final_stats=1 "${dict[@]}" -artifact_prefix="$art/" \
    ${FUZZ_ARGS:-} "$work" "$FUZZ_DIR/corpus/$t" >"$log" 2>&1
  rc=$?
  runs=$(grep -Eo '^Done [0-9]+ runs in [0-9]+ second\(s\)' "$log" | tail -1)
  [ -n "$runs" ] || runs=$(grep -Eo '^#[0-9]+' "$log" | tail -1 | sed 's/^#/last status line: #/')
  new_artifacts=$(( $(ls "$art" 2>/dev/null | wc -l) - before ))
  if [ "$rc" -eq 0 ] && [ "$new_artifacts" -eq 0 ]; then
    verdict="no crash"
  else
    verdict="CRASH (exit $rc): $(ls -t "$art" | head -n "$((new_artifacts > 0 ? new_artifacts : 1))" | sed "s|^|$art/|" | tr '\n' ' ')"
    reason=$(grep -m1 -E '^==[0-9]+==ERROR|^SUMMARY|deadly signal|ALARM|out-of-memory|strict check failed|undocumented exception' "$log")
    [ -n "$reason" ] && verdict="$verdict; $reason"
    status=1
  fi
  corpus_size=$(ls "$work" | wc -l)
  line="fuzz_$t: ${runs:-no run count (see $log)}; corpus $corpus_size files; $verdict"
  echo "$line"
  summary+=("$line")
done

echo "== summary (${SECONDS_PER_TARGET}s per target, $(nproc) cores)"
printf '%s\n' "${summary[@]}"
exit $status
