#!/usr/bin/env bash
# uhpc campaign: bad campaign files (message, exit 2, nothing written); a 4-task
# static-then-fatigue campaign run uninterrupted, interrupted by SIGTERM and by SIGKILL of the
# runner, resumed: the collected tables (without wall_s) and the results are identical.
set -u
UHPC="$1"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }
cd "$T"

# ---- bad input ----
base='"lattice": {"specimen": "prism:1.44,1.44,2.88", "particle_diameter_mm": 0.48}'
bad() { # name, campaign JSON, expected message (fixed string)
    msg="$3"; echo "$2" > bad.json
    "$UHPC" campaign plan bad.json --out bd 2>err; rc=$?
    check "$1" '[ $rc -eq 2 ] && grep -q -F -- "$msg" err && [ ! -e bd ]'
    [ $rc -eq 2 ] && grep -q -F -- "$msg" err || cat err
}
bad "no protocol" "{$base}" 'bad.json: missing required key "protocol"'
bad "unknown key" "{$base, \"protocol\": \"static\", \"axis\": []}" 'bad.json: unknown key "axis"'
bad "bad protocol" "{$base, \"protocol\": \"creep\"}" 'key "protocol" = "creep": expected static, fatigue or static-then-fatigue'
bad "two scene sources" "{$base, \"scene\": \"x.h5\", \"protocol\": \"static\"}" 'give one of "scene", "lattice", "pack"'
bad "missing scene file" "{\"scene\": \"nope.h5\", \"protocol\": \"static\"}" 'key "scene":'
bad "no scene" "{\"protocol\": \"static\"}" 'no scene'
bad "axis key checked by the run tables" "{$base, \"protocol\": \"static\", \"axes\": [{\"key\": \"bond.binder.sigmax\", \"values\": [1e7]}]}" 'bad.json: task 0: unknown key "bond.binder.sigmax"'
bad "axis value checked by the run tables" "{$base, \"protocol\": \"static\", \"axes\": [{\"key\": \"s_upper\", \"values\": [0.8, 2]}]}" 'bad.json: task 1: key "fatigue.s_upper" = 2 is out of range'
bad "zip lengths" "{$base, \"protocol\": \"static\", \"combine\": \"zip\", \"axes\": [{\"key\": \"delta\", \"values\": [3, 6]}, {\"key\": \"s_upper\", \"values\": [0.8]}]}" '"zip" needs axes of one length'
bad "seed without pack" "{$base, \"protocol\": \"static\", \"axes\": [{\"key\": \"seed\", \"values\": [1, 2]}]}" 'the seed axis needs a "pack" recipe'
bad "unknown material" "{$base, \"protocol\": \"static\", \"materials\": {\"binder\": {}}, \"axes\": [{\"key\": \"material\", \"values\": [\"uhpc\"]}]}" 'expected the name of an entry of "materials"'
bad "fatigue without reference" "{$base, \"protocol\": \"fatigue\"}" 'protocol fatigue needs fatigue.reference_strength_pa'
bad "empty axis" "{$base, \"protocol\": \"static\", \"axes\": [{\"key\": \"delta\", \"values\": []}]}" 'key "axes[0].values" is empty'
bad "same inputs twice" "{$base, \"protocol\": \"static\", \"axes\": [{\"key\": \"delta\", \"values\": [3, 3]}]}" 'have the same inputs'
mkdir other && touch other/x
echo "{$base, \"protocol\": \"static\"}" > ok.json
"$UHPC" campaign plan ok.json --out other 2>err; rc=$?
check "non-campaign --out refused" '[ $rc -eq 2 ] && grep -q "without campaign.json" err && [ -e other/x ] && [ ! -e other/campaign.json ]'
"$UHPC" campaign run nowhere 2>err; rc=$?
check "run without manifest exit 2" '[ $rc -eq 2 ] && grep -q "nowhere: no campaign.json" err'
"$UHPC" campaign frobnicate x 2>err; rc=$?
check "unknown subcommand exit 2" '[ $rc -eq 2 ] && grep -q "unknown subcommand" err'

# ---- a 4-task campaign ----
cat > c.json <<JSON
{
  "name": "mini",
  $base,
  "params": {"damping": 0.3,
             "bond": {"binder": {"sigma_yield": 6e6, "sigma_max": 60e6, "ratio_sigma_fat": 0.7}},
             "static": {"platen_speed": 0.5, "max_strain": 0.004},
             "fatigue": {"cycle_period_s": 4e-5, "max_cycles": 4},
             "output": {"output_every": 100, "checkpoint_every": 1}},
  "protocol": "static-then-fatigue",
  "axes": [{"key": "delta", "values": [1, 3]}, {"key": "s_upper", "values": [0.7, 0.9]}]
}
JSON
for d in A B C; do "$UHPC" campaign plan c.json --out $d --quiet; done
check "plan: 4 task folders" '[ $(ls A/tasks | wc -l) -eq 4 ] && [ -f A/campaign.json ]'
check "same inputs, same task names" 'diff <(ls A/tasks) <(ls B/tasks) >/dev/null'
check "task params carry the axis values" 'grep -q "\"s_upper\": 0.9" A/tasks/*/params.json && grep -q "\"delta_n\": 3" A/tasks/*/params.json'
"$UHPC" campaign status A > st; check "status: all pending" 'grep -q "4 tasks: 0 done, 0 running, 4 pending" st'

ls -R A > before
"$UHPC" campaign run A --threads 0 2>err; rc=$?
check "--threads 0 refused, nothing written" '[ $rc -eq 2 ] && grep -q "uhpc campaign: error: option --threads: 0 is out of range" err && ls -R A | diff before - >/dev/null'
"$UHPC" campaign status A > st; check "status after a refused option: all pending" 'grep -q "4 tasks: 0 done, 0 running, 4 pending" st'
"$UHPC" campaign run A --jobs 2 --quiet; rc=$?
check "uninterrupted run ok" '[ $rc -eq 0 ]'
"$UHPC" campaign status A > st; check "status: all done" 'grep -q "4 tasks: 4 done" st'
"$UHPC" campaign collect A --out A/table.csv --quiet
check "table: header and 4 rows" '[ $(wc -l < A/table.csv) -eq 5 ] && head -1 A/table.csv | grep -q "axis:delta,axis:s_upper,protocol,state,material,delta,s_upper,s_lower,youngs_modulus_pa,strength_pa,strain_at_peak,cycles_to_failure,runout,cycles_done,wall_s,device,results"'
check "table: axis values as written" 'grep -q ",1,0.7,static-then-fatigue,done,binder,1,0.7,0.05," A/table.csv'
t0=$(date +%s.%N); "$UHPC" campaign run A --quiet; t1=$(date +%s.%N)
check "rerun of a finished campaign does nothing" 'awk "BEGIN{exit !($t1 - $t0 < 2)}"'

# the table without the wall-clock column
nowall() { awk -F, 'NR==1{for(i=1;i<=NF;i++) if($i=="wall_s") w=i} {s=""; for(i=1;i<=NF;i++) if(i!=w) s=s (s==""?"":",") $i; print s}' "$1"; }
same_results() { # campaign dir: every task's results equal A's
    local ok=0
    for t in A/tasks/*/; do
        id=$(basename "$t")
        for f in static fatigue; do
            h5diff -q "A/tasks/$id/$f.h5" "$1/tasks/$id/$f.h5" /timeseries /timeseries || ok=1
        done
        h5diff -q "A/tasks/$id/fatigue.h5" "$1/tasks/$id/fatigue.h5" /cycles /cycles || ok=1
    done
    return $ok
}

# SIGTERM to the runner: the running tasks checkpoint, exit 130; a rerun resumes
setsid "$UHPC" campaign run B --jobs 2 --quiet 2>B.err & pid=$!
sleep 1.5; kill -TERM $pid; wait $pid; rc=$?
check "SIGTERM: exit 130" '[ $rc -eq 130 ] && grep -q "run again to resume" B.err'
[ $rc -eq 130 ] || { echo "rc=$rc"; cat B.err; }
"$UHPC" campaign status B > st
check "SIGTERM: tasks left with checkpoints" 'grep -qE "[1-9][0-9]* pending \([1-9]" st'
"$UHPC" campaign run B --jobs 2 --quiet; rc=$?
check "resume after SIGTERM ok" '[ $rc -eq 0 ]'
"$UHPC" campaign collect B --out B/table.csv --quiet
check "SIGTERM + resume: same table" 'diff <(nowall A/table.csv) <(nowall B/table.csv)'
if command -v h5diff >/dev/null; then check "SIGTERM + resume: same results" 'same_results B'; fi

# SIGKILL of the runner: its tasks get SIGTERM from the kernel (parent death) and checkpoint
setsid "$UHPC" campaign run C --jobs 2 --quiet 2>C.err & pid=$!
sleep 1.5; kill -KILL $pid; wait $pid 2>/dev/null
for i in $(seq 100); do "$UHPC" campaign status C | grep -q " 0 running" && break; sleep 0.1; done
"$UHPC" campaign status C > st
check "SIGKILL: nothing running, not all done" 'grep -q " 0 running" st && ! grep -q "4 done" st'
"$UHPC" campaign run C --jobs 1 --threads 1 --quiet; rc=$?
check "resume after SIGKILL ok" '[ $rc -eq 0 ]'
"$UHPC" campaign collect C --out C/table.csv --quiet
check "SIGKILL + resume: same table" 'diff <(nowall A/table.csv) <(nowall C/table.csv)'
if command -v h5diff >/dev/null; then check "SIGKILL + resume: same results" 'same_results C'; fi

# a task that fails at run time on one axis value (dt 1e-3 s is above the critical step, found
# when the run starts): the other tasks finish; the failure (stage, message, exit status) is
# recorded and the task is not run again unless --retry-failed
echo "{$base, \"protocol\": \"static\", \"params\": {\"damping\": 0.3, \"static\": {\"platen_speed\": 0.5, \"max_strain\": 0.0005}}, \"axes\": [{\"key\": \"dt\", \"values\": [0, 1e-3, 5e-9]}]}" > f.json
"$UHPC" campaign plan f.json --out F --quiet
"$UHPC" campaign run F --jobs 2 --quiet 2>err; rc=$?
check "failed task: exit 1, message" '[ $rc -eq 1 ] && grep -q "1 of 3 tasks failed (1 in this run; uhpc campaign status F names their logs; --retry-failed runs them again)" err' || cat err
"$UHPC" campaign status F > st
check "the other tasks finished" 'grep -q "3 tasks: 2 done, 0 running, 0 pending (0 with a checkpoint), 1 failed" st' || cat st
check "status: the failed task, its exit status and message" 'grep -q "task 1 (tasks/[0-9a-f]*) failed in static, exit status 2: .*critical time step" st'
check "status: its log and the last line of it" 'grep -q "log: F/tasks/.*/log.txt" st && grep -q "last log line: uhpc campaign task 1: static failed: .*critical time step" st'
flog=$(ls F/tasks/*/failed.json | head -1); flog=$(dirname "$flog")/log.txt
check "the log holds the error" 'grep -q "critical time step" "$flog"'
check "failed.json records the exit status" 'grep -q "\"exit_status\": 2" F/tasks/*/failed.json'
"$UHPC" campaign status F --json > sj
check "status --json: failed task with exit_status and log_tail" 'grep -q "\"failed\": 1" sj && grep -q "\"exit_status\": 2" sj && grep -q "\"log_tail\": \"uhpc campaign task 1: static failed" sj'
"$UHPC" campaign run F --quiet 2>err; rc=$?
check "rerun: the failed task is not run again" '[ $rc -eq 1 ] && [ $(grep -c "start, pid" "$flog") -eq 1 ] && grep -q "1 of 3 tasks failed (0 in this run" err' || cat err
"$UHPC" campaign run F 2>err >/dev/null
check "rerun: the runner says so" 'grep -q "1 failed tasks not run again (uhpc campaign status F names them; --retry-failed runs them)" err' || cat err
"$UHPC" campaign task F 1 2>err; rc=$?
check "campaign task on a failed task: exit 1, names --retry-failed" '[ $rc -eq 1 ] && grep -q "task 1 (tasks/[0-9a-f]*) failed earlier in static: .*critical time step.*--retry-failed runs it again" err' || cat err
"$UHPC" campaign submit F --no-submit 2>err; rc=$?
check "submit leaves the failed task out" '[ $rc -eq 2 ] && grep -q "every task is done or failed (1 failed; --retry-failed submits them again)" err && [ ! -e F/slurm/array.sbatch ]' || cat err
"$UHPC" campaign submit F --no-submit --retry-failed --quiet
check "submit --retry-failed: the failed task, run with --retry-failed" 'grep -q "^#SBATCH --array=1$" F/slurm/array.sbatch && grep -q "\"\$SLURM_ARRAY_TASK_ID\" --device cpu --retry-failed$" F/slurm/array.sbatch'
"$UHPC" campaign run F --retry-failed --quiet 2>err; rc=$?
check "--retry-failed runs it again (and it fails again)" '[ $rc -eq 1 ] && [ $(grep -c "start, pid" "$flog") -eq 2 ] && grep -q "1 of 3 tasks failed (1 in this run" err'
# a task process killed from outside (SIGKILL, as by the OOM killer) is recorded as failed
echo "{$base, \"protocol\": \"static\", \"params\": {\"damping\": 0.3, \"static\": {\"platen_speed\": 0.05, \"max_strain\": 0.004}}}" > k.json
"$UHPC" campaign plan k.json --out KL --quiet
"$UHPC" campaign run KL --quiet 2>err & rpid=$!
for i in $(seq 100); do grep -q "static" KL/tasks/*/log.txt 2>/dev/null && break; sleep 0.1; done
tpid=$(pgrep -P $rpid | head -1)
[ -n "$tpid" ] && kill -KILL "$tpid"
wait $rpid; rc=$?
"$UHPC" campaign status KL > st
check "killed task: runner exit 1, failed with exit status 137" '[ -n "$tpid" ] && [ $rc -eq 1 ] && grep -q "1 failed" st && grep -q "failed in process, exit status 137: the task process was killed by signal 9" st' || { cat err st; }

# a pack recipe with a seed axis: each task builds its own scene
SRC="${UHPC_SOURCE:-$(cd "$(dirname "$0")/../.." && pwd)}"
pk="\"pack\": {\"args\": [\"--meshes\", \"$SRC/data/grains\", \"--specimen\", \"prism:1.92,1.92,3.84\", \"--aggregate-fraction\", \"0\", \"--packing-density\", \"0.5\", \"--quiet\"]}"
bad "pack task parameters checked at plan time" "{$pk, \"protocol\": \"static\", \"params\": {\"fatigue\": {\"s_uper\": 0.8}}, \"axes\": [{\"key\": \"seed\", \"values\": [1, 2]}]}" 'bad.json: task 0: unknown key "fatigue.s_uper"'
bad "pack args with --seed" "{\"pack\": {\"args\": [\"--seed\", \"3\"]}, \"protocol\": \"static\"}" 'the campaign sets --out and --seed'
# 2 seeds x 2 dampings: 4 tasks, 2 scenes (a recipe and seed is packed once, for every task
# that uses it)
echo "{$pk, \"protocol\": \"static\", \"params\": {\"static\": {\"platen_speed\": 0.5, \"max_strain\": 0.0005}}, \"axes\": [{\"key\": \"seed\", \"values\": [1, 2]}, {\"key\": \"damping\", \"values\": [0.3, 0.31]}]}" > p.json
"$UHPC" campaign plan p.json --out P --quiet && "$UHPC" campaign run P --jobs 2 --quiet 2>err; rc=$?
check "pack campaign runs" '[ $rc -eq 0 ] && grep -q "4 tasks: 4 done" <("$UHPC" campaign status P)' || cat err P/tasks/*/log.txt
check "one scene per seed, shared by its tasks" '[ $(ls P/scenes/pack-*.h5 | wc -l) -eq 2 ] && [ $(ls P/tasks/*/scene.h5 2>/dev/null | wc -l) -eq 0 ]'
check "each scene packed with its seed" '[ "$(cat P/scenes/pack-*.pack.json | grep -o "\"seed\": *[0-9]*" | tr -d " " | sort | tr "\n" " ")" = "\"seed\":1 \"seed\":2 " ]'

# uhpc report runs reads the collected table as its runs manifest
"$UHPC" report runs A/table.csv --out rep --quiet 2>err; rc=$?
check "report runs reads the table" '[ $rc -eq 0 ] && [ -f rep/runs.json ] && grep -q "\"material\": \"binder\"" rep/runs.json'

# the Slurm array script
"$UHPC" campaign plan c.json --out S --quiet
"$UHPC" campaign submit S --partition gpu --gpus-per-task 1 --time 01:00:00 --max-parallel 2 --sbatch-arg=--account=abc --no-submit --quiet; rc=$?
sb=S/slurm/array.sbatch
check "sbatch written" '[ $rc -eq 0 ] && [ -f $sb ]'
check "sbatch array over the tasks, %M" 'grep -q "^#SBATCH --array=0-3%2$" $sb'
check "sbatch options" 'grep -q "^#SBATCH --partition=gpu$" $sb && grep -q "^#SBATCH --gpus-per-task=1$" $sb && grep -q "^#SBATCH --time=01:00:00$" $sb && grep -q "^#SBATCH --account=abc$" $sb && grep -q "^#SBATCH --requeue$" $sb && grep -q "^#SBATCH --signal=B:TERM@120$" $sb'
check "sbatch runs campaign task with the array index" 'grep -q "campaign task .*/S'"'"' \"\$SLURM_ARRAY_TASK_ID\" --device gpu$" $sb'
# one task by hand is idempotent: runs, then exits at once
"$UHPC" campaign task S 2 --quiet; rc=$?
"$UHPC" campaign status S > st
check "campaign task runs one task" '[ $rc -eq 0 ] && grep -q "4 tasks: 1 done" st'
t0=$(date +%s.%N); "$UHPC" campaign task S 2 --quiet; rc=$?; t1=$(date +%s.%N)
check "campaign task on a done task exits 0 at once" '[ $rc -eq 0 ] && awk "BEGIN{exit !($t1 - $t0 < 1)}"'
"$UHPC" campaign submit S --no-submit --quiet
check "the array skips done tasks" 'grep -q "^#SBATCH --array=0,1,3$" $sb'
"$UHPC" campaign task S 9 2>err; rc=$?
check "task index out of range exit 2" '[ $rc -eq 2 ] && grep -q "the campaign has 4 tasks" err'

echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
