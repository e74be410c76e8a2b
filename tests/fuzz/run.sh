#!/usr/bin/env bash
# Build the libFuzzer targets with clang (ASan + UBSan, undefined behaviour fatal) from the few
# sources they need and run each for a bounded time from its seed corpus; any crash, leak,
# undefined behaviour or timeout fails. usage: tests/fuzz/run.sh [SECONDS per target, default 30]
set -euo pipefail
SECS="${1:-30}"
SRC="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
B="$(mktemp -d)"; trap 'rm -rf "$B"' EXIT
command -v clang >/dev/null || { echo "SKIP: clang not installed (Debian package clang)"; exit 0; }
CF="-g -O1 -std=c11 -D_GNU_SOURCE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -I$SRC/include $(pkg-config --cflags jansson)"
LIBS="$(pkg-config --libs jansson) -lcrypto -lm"
CORE="$SRC/core/error.c $SRC/core/fileio.c $SRC/core/progress.c"
clang $CF -o "$B/fuzz_cfg" "$SRC/tests/fuzz/fuzz_cfg.c" $CORE "$SRC/core/config.c" $LIBS \
    -DUHPC_VERSION='"fuzz"' -DUHPC_GIT_REVISION='"fuzz"'
clang $CF -o "$B/fuzz_csv" "$SRC/tests/fuzz/fuzz_csv.c" $CORE "$SRC/report/csv.c" $LIBS \
    -DUHPC_VERSION='"fuzz"' -DUHPC_GIT_REVISION='"fuzz"'
for t in cfg csv; do
    mkdir -p "$B/corpus_$t"
    cp "$SRC/tests/fuzz/corpus/$t/"* "$B/corpus_$t/"
    echo "fuzz_$t: $SECS s"
    (cd "$B" && ./fuzz_$t -max_total_time="$SECS" -timeout=10 -rss_limit_mb=2048 \
        -max_len=4096 -print_final_stats=1 "corpus_$t" 2>"$B/log_$t") || {
        tail -40 "$B/log_$t"; echo "FAIL: fuzz_$t"; exit 1; }
    grep -E "^stat::number_of_executed_units|^Done" "$B/log_$t" || tail -3 "$B/log_$t"
done
echo "fuzz: all targets clean"
