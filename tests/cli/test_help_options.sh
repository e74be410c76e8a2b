#!/usr/bin/env bash
# Every option a command accepts is described in its --help: the options are read from the
# getopt_long tables in tools/cmd_*.c (and the shared entries of tools/cli.h), so an option
# added to a table without a help line fails here. "Described" = a help line whose first
# column (the text before the first double space) starts with --NAME. --version works on
# every command and sub-command. The README's copy of `uhpc --help`
# is the program's, and every command has its docs/<command>.md.
# Usage: test_help_options.sh UHPC [SOURCE_DIR] (default $UHPC_SOURCE, set by ctest)
set -u
UHPC="$1"; SRC="${2:-${UHPC_SOURCE:?UHPC_SOURCE or a second argument: the source tree}}"
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }

# The --help command of each function that holds an option table (file:function). A table in a
# function missing here fails, so a new command or sub-command must be added.
declare -A helpcmd=(
    [cmd_calibrate.c:uhpc_cmd_calibrate]="calibrate"
    [cmd_campaign.c:uhpc_cmd_campaign]="campaign"
    [cmd_damage_map.c:fit_main]="damage-map fit"
    [cmd_damage_map.c:uhpc_cmd_damage_map]="damage-map"
    [cmd_export.c:export_grains]="export grains"
    [cmd_export.c:uhpc_cmd_export]="export"
    [cmd_loop.c:uhpc_cmd_loop]="loop"
    [cmd_pack.c:uhpc_cmd_pack]="pack"
    [cmd_pipeline.c:uhpc_cmd_pipeline]="pipeline"
    [cmd_report.c:uhpc_cmd_report]="report"
    [cmd_run.c:uhpc_cmd_run]="run"
    [cmd_scene.c:uhpc_cmd_scene]="scene"
    [cmd_segment.c:uhpc_cmd_segment]="segment"
    [cmd_stitch.c:uhpc_cmd_stitch]="stitch"
)

# "FILE FUNCTION OPTION" for every entry of every option table; the shared UHPC_CLI_OPT_*
# macros resolved through cli.h, UHPC_CLI_OPTS_END = --json --quiet --help.
tables=$(
    for f in "$SRC"/tools/cmd_*.c; do
        awk -v file="$(basename "$f")" -v clih="$SRC/tools/cli.h" '
            BEGIN {
                while ((getline l < clih) > 0)
                    if (match(l, /#define UHPC_CLI_OPT_[A-Z_]+ +\{"[a-z0-9-]+"/)) {
                        split(substr(l, RSTART, RLENGTH), w, /[ "{]+/)
                        macro[w[2]] = w[3]
                    }
            }
            /^(static )?int [a-z_0-9]+\(/ {
                match($0, /int [a-z_0-9]+\(/); fn = substr($0, RSTART + 4, RLENGTH - 5)
            }
            /struct option [a-z_0-9]+\[\] *=/ { intab = 1; ntab++ }
            intab {
                s = $0
                while (match(s, /\{"[a-z0-9-]+"/)) {
                    print file, fn, substr(s, RSTART + 2, RLENGTH - 3); s = substr(s, RSTART + RLENGTH)
                }
                s = $0
                while (match(s, /UHPC_CLI_OPTS?_[A-Z_]+/)) {
                    m = substr(s, RSTART, RLENGTH); s = substr(s, RSTART + RLENGTH)
                    if (m == "UHPC_CLI_OPTS_END") { print file, fn, "json"; print file, fn, "quiet"; print file, fn, "help" }
                    else if (m in macro) print file, fn, macro[m]
                    else print file, fn, "UNRESOLVED:" m
                }
                if ($0 ~ /\};/) intab = 0
            }
            END { if (!ntab) print file, "-", "NO_TABLE" }' "$f"
    done
)
check "option tables found" '[ $(printf "%s\n" "$tables" | wc -l) -gt 100 ]'

declare -A helptext
while read -r file fn opt; do
    key="$file:$fn"
    if [ "$opt" = NO_TABLE ]; then
        echo "FAIL: $file has no getopt_long option table"; fail=$((fail+1)); continue
    fi
    if [[ "$opt" == UNRESOLVED:* ]]; then
        echo "FAIL: $key: ${opt#UNRESOLVED:} is not a UHPC_CLI_OPT_* entry of tools/cli.h"
        fail=$((fail+1)); continue
    fi
    if [ -z "${helpcmd[$key]+x}" ]; then
        echo "FAIL: $key has an option table but no --help command in this test"
        fail=$((fail+1)); continue
    fi
    hc="${helpcmd[$key]}"
    if [ -z "${helptext[$hc]+x}" ]; then
        # shellcheck disable=SC2086
        helptext[$hc]="$("$UHPC" $hc --help 2>&1)"
        rc=$?
        check "uhpc $hc --help exits 0" '[ $rc -eq 0 ]'
        check "uhpc $hc --help has the common footer" '[[ "${helptext[$hc]}" == *"--version (uhpc"* ]]'
        # shellcheck disable=SC2086
        v="$("$UHPC" $hc --version 2>&1)"; rc=$?
        check "uhpc $hc --version" '[ $rc -eq 0 ] && [[ "$v" == "uhpc "* ]]'
    fi
    [ "$opt" = help ] && continue # the footer describes --help
    # the first column of the help lines that begin with an option
    if printf "%s\n" "${helptext[$hc]}" | sed -n 's/^ *\(--[^ ].*\)$/\1/p' | sed 's/  .*//' |
        grep -Eq -- "(^|[ ,|/])--$opt([^a-z0-9-]|$)"; then
        pass=$((pass+1))
    else
        echo "FAIL: uhpc $hc --help: --$opt is accepted ($file, $fn) but has no help line"
        fail=$((fail+1))
    fi
done <<<"$tables"

# the README's copy of `uhpc --help` is the program's
readme=$(sed -n '/^    \$ build\/tools\/uhpc --help$/,/^    input (nothing written)/p' "$SRC/README.md" | sed '1d;s/^    //')
check "README's uhpc --help is the program's" '[ -n "$readme" ] && [ "$readme" = "$("$UHPC" --help)" ]'

# one reference page per command
for c in $("$UHPC" --help | sed -n 's/^  \([a-z-]*\)  .*/\1/p'); do
    check "docs/$c.md exists" '[ -f "$SRC/docs/$c.md" ]'
done

echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
