#!/usr/bin/env bash
# Runs every libFuzzer target in tests/fuzz for a fixed time each, one after another, on a scratch
# copy of the committed seeds (the committed corpus never grows), and reports per target the
# executions, the time taken, the coverage and the result.
#
#   tests/fuzz/run.sh MINUTES [BUILD_DIR]            e.g. run.sh 2 build-san, run.sh 0.5
#   tests/fuzz/run.sh --seconds N [BUILD_DIR]        CI: run.sh --seconds 60 build-san
#   options: --only NAME (repeatable, e.g. --only fuzz-gt-bop), --keep (keep the scratch folder)
#
# BUILD_DIR (default build-san) must be configured as in tests/fuzz/README.md. Exits 1 when any
# target found a crash, leak, sanitizer report, timeout or out-of-memory; the output names the
# file holding the input. Exit 2: usage error or a target is not built.
set -u
usage() { sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; }

seconds="" build="" keep=0 only=()
while [ $# -gt 0 ]; do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --seconds) seconds="${2:-}"; shift 2 ;;
    --keep) keep=1; shift ;;
    --only) only+=("${2:-}"); shift 2 ;;
    -*) echo "run.sh: unknown option $1" >&2; usage >&2; exit 2 ;;
    *) if [ -z "$seconds" ]; then seconds=$(awk -v m="$1" 'BEGIN { if (m + 0 > 0) printf "%d", m * 60 + 0.5 }')
         [ -n "$seconds" ] || { echo "run.sh: MINUTES must be a positive number, got '$1'" >&2; exit 2; }
       elif [ -z "$build" ]; then build="$1"
       else echo "run.sh: too many arguments" >&2; usage >&2; exit 2; fi
       shift ;;
  esac
done
case "$seconds" in ''|*[!0-9]*|0) echo "run.sh: give MINUTES or --seconds N (a positive whole number)" >&2; usage >&2; exit 2 ;; esac

here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
build="${build:-build-san}"
case "$build" in /*) ;; *) build="$root/$build" ;; esac

# name, -max_len (a little over the largest useful input: bigger inputs only slow the search), dictionary
targets=(
  "fuzz-model-bytes 16384 model.dict"
  "fuzz-model-payload 16384 model.dict"
  "fuzz-detections 8192 json.dict"
  "fuzz-gt-bop 8192 json.dict"
  "fuzz-gt-vot 2048 -"
  "fuzz-gt-json-boxes 4096 json.dict"
  "fuzz-negative-pool 8192 -"
  "fuzz-camera 1024 json.dict"
  "fuzz-rank-descriptor 65536 json.dict"
)

scratch=$(mktemp -d "${TMPDIR:-/tmp}/dtt-fuzz-run.XXXXXX")
# The path-taking targets write each input to a file under $TMPDIR: on tmpfs that is about ten
# times faster than on a disk (3,000 runs of fuzz-gt-vot: 1 s against 12 s on ext4).
fuzz_tmp="${TMPDIR:-}"
if [ -z "$fuzz_tmp" ] && [ -d /dev/shm ] && [ -w /dev/shm ]; then fuzz_tmp=/dev/shm; fi
# UBSan reports must stop the run like ASan's do, or libFuzzer would not keep the input.
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}"
failed=0
summary=()
for t in "${targets[@]}"; do
  read -r name max_len dict <<<"$t"
  if [ ${#only[@]} -gt 0 ] && ! printf '%s\n' "${only[@]}" | grep -qx "$name"; then continue; fi
  exe="$build/tests/fuzz/$name"
  if [ ! -x "$exe" ]; then
    echo "run.sh: $exe is not built (ninja -C $build fuzz)" >&2
    rm -rf "$scratch"; exit 2
  fi
  mkdir -p "$scratch/corpus/$name" "$scratch/artifacts/$name"
  cp "$here/corpus/$name/"* "$scratch/corpus/$name/" 2>/dev/null
  log="$scratch/$name.log"
  args=(-max_total_time="$seconds" -max_len="$max_len" -timeout=10 -rss_limit_mb=2048
        -print_final_stats=1 -artifact_prefix="$scratch/artifacts/$name/")
  [ "$dict" != "-" ] && args+=(-dict="$here/$dict")
  echo "== $name: ${seconds} s, -max_len=$max_len"
  start=$(date +%s.%N)
  TMPDIR="${fuzz_tmp:-/tmp}" "$exe" "${args[@]}" "$scratch/corpus/$name" >"$log" 2>&1
  rc=$?
  took=$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  cov=$(grep -o 'cov: [0-9]* ft: [0-9]*' "$log" | tail -1)
  corp=$(grep -o 'corp: [0-9]*/[0-9]*[a-zA-Z]*' "$log" | tail -1)
  if [ $rc -eq 0 ]; then
    result="ok"
  else
    failed=1
    artifact=$(sed -n 's/.*Test unit written to \(.*\)$/\1/p' "$log" | tail -1)
    kind=$(grep -m1 -oE 'ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer): [a-zA-Z-]+|runtime error: .*|SUMMARY: UndefinedBehaviorSanitizer.*' "$log")
    result="FAILED (exit $rc: ${kind:-see log}); input: ${artifact:-none written}; log: $log"
    # The report itself, so that CI logs show the stack without the scratch folder.
    sed -n '/^==[0-9]*==ERROR\|runtime error:/,/^SUMMARY/p' "$log" | head -60
    keep=1
  fi
  line="$name: ${execs:-?} execs in ${took} s (${rate:-?} exec/s), ${cov:-cov: ?}, ${corp:-corp: ?}: $result"
  echo "$line"
  summary+=("$line")
done

echo "== summary (${seconds} s per target)"
printf '%s\n' "${summary[@]}"
if [ $keep -eq 1 ]; then echo "scratch folder (logs, grown corpus, crash inputs): $scratch"; else rm -rf "$scratch"; fi
exit $failed
