#!/usr/bin/env bash
# uhpc campaign submit through a real one-node Slurm started here (munged, slurmctld, slurmd as
# root, proctrack/linuxproc, task/none: no systemd or cgroups needed). A 6-task campaign through
# the job array gives the table of `uhpc campaign run`; a second one, with one array task
# cancelled (scancel) and one sent SIGTERM mid-run, resubmitted, gives the same table again.
# The cluster has no accounting (slurmdbd needs MySQL): campaign status counts from the task
# folders; where sacct answers (a cluster with accounting), its states are checked as well.
# Without the Slurm binaries or root: skipped (77), unless UHPC_REQUIRE_SLURM=1 (CI), then failed.
set -u
UHPC="$1"; T="$(mktemp -d)"; chmod 755 "$T"
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }
need_fail() {
    echo "cli_campaign_slurm: $1"
    if [ "${UHPC_REQUIRE_SLURM:-0}" = 1 ]; then rm -rf "$T"; exit 1; fi
    echo "cli_campaign_slurm: skipped (set UHPC_REQUIRE_SLURM=1 to make this a failure)"; rm -rf "$T"; exit 77
}
for b in munged mungekey slurmctld slurmd sbatch squeue scancel sinfo; do
    command -v $b >/dev/null || PATH="$PATH:/usr/sbin" command -v $b >/dev/null || need_fail "$b not found (Debian packages munge, slurmctld, slurmd, slurm-client)"
done
export PATH="$PATH:/usr/sbin"
[ "$(id -u)" = 0 ] || need_fail "the daemons are started as root; running as uid $(id -u)"

S="$T/slurm"; mkdir -p "$S/spool" "$S/state" "$S/log"; chmod 700 "$S"
stop() {
    for p in slurmd slurmctld munged; do
        [ -f "$S/$p.pid" ] && kill "$(cat "$S/$p.pid")" 2>/dev/null
    done
    sleep 0.5; rm -rf "$T"
}
trap stop EXIT
logs() { for f in "$S"/munged.log "$S"/log/*.log; do echo "---- $f"; tail -n 40 "$f"; done; }
mungekey --create --keyfile="$S/munge.key" --force >/dev/null 2>&1 && chmod 600 "$S/munge.key"
munged --force --socket="$S/munge.sock" --key-file="$S/munge.key" --pid-file="$S/munged.pid" \
    --log-file="$S/munged.log" --seed-file="$S/munged.seed" || { logs; echo "FAIL: munged did not start"; exit 1; }
H=$(hostname -s)
# ports of this test run, away from a system Slurm's 6817/6818
port=$((40000 + ($$ % 10000) * 2))
cat > "$S/slurm.conf" <<CONF
ClusterName=uhpctest
SlurmctldHost=$H
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$S/munge.sock
CredType=cred/munge
SlurmctldPort=$port
SlurmdPort=$((port + 1))
StateSaveLocation=$S/state
SlurmdSpoolDir=$S/spool
SlurmctldPidFile=$S/slurmctld.pid
SlurmdPidFile=$S/slurmd.pid
SlurmctldLogFile=$S/log/slurmctld.log
SlurmdLogFile=$S/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SwitchType=switch/none
MpiDefault=none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
ReturnToService=2
InactiveLimit=0
MinJobAge=30
KillWait=10
NodeName=$H CPUs=$(nproc) State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$S/slurm.conf"
slurmctld -f "$SLURM_CONF" && slurmd -f "$SLURM_CONF" || { logs; echo "FAIL: slurm daemons did not start"; exit 1; }
up=0
for i in $(seq 60); do sinfo -h -o %t 2>/dev/null | grep -q idle && { up=1; break; }; sleep 0.5; done
[ $up = 1 ] || { logs; echo "FAIL: the Slurm node did not become idle within 30 s"; exit 1; }
pass=$((pass+1))

drain() { # wait (at most $1 s) until the queue is empty
    for i in $(seq $((2 * $1))); do [ -z "$(squeue -h 2>/dev/null)" ] && return 0; sleep 0.5; done
    return 1
}
nowall() { awk -F, 'NR==1{for(i=1;i<=NF;i++) if($i=="wall_s") w=i} {s=""; for(i=1;i<=NF;i++) if(i!=w) s=s (s==""?"":",") $i; print s}' "$1"; }

cd "$T"
cat > c.json <<'JSON'
{
  "name": "slurm-test",
  "lattice": {"specimen": "prism:1.44,1.44,2.88", "particle_diameter_mm": 0.48},
  "params": {"damping": 0.3,
             "bond": {"binder": {"sigma_yield": 6e6, "sigma_max": 60e6, "ratio_sigma_fat": 0.7}},
             "static": {"platen_speed": 0.5, "max_strain": 0.004},
             "fatigue": {"cycle_period_s": 2e-5, "max_cycles": 6},
             "output": {"output_every": 100, "checkpoint_every": 1}},
  "protocol": "static-then-fatigue",
  "axes": [{"key": "delta", "values": [1, 3]}, {"key": "s_upper", "values": [0.7, 0.8, 0.9]}]
}
JSON
for d in L A K; do "$UHPC" campaign plan c.json --out $d --quiet; done
"$UHPC" campaign run L --jobs 2 --quiet && "$UHPC" campaign collect L --out L/table.csv --quiet
check "local reference campaign" '[ $(wc -l < L/table.csv) -eq 7 ]'

t0=$(date +%s)
"$UHPC" campaign submit A --max-parallel 2 --quiet; rc=$?
check "submit: job id written" '[ $rc -eq 0 ] && [ -s A/slurm/job_id ]'
"$UHPC" campaign status A > st0
check "status names the Slurm job and its queued tasks" 'grep -qE "slurm job $(cat A/slurm/job_id) \((squeue|sacct)\): [0-9]+ (PENDING|RUNNING)" st0' || cat st0
drain 45; rc=$?; t1=$(date +%s)
check "the 6-task array finished" '[ $rc -eq 0 ]'
echo "6-task campaign through Slurm: $((t1 - t0)) s"
"$UHPC" campaign status A > st
check "status after Slurm: all done, from the task folders" 'grep -q "6 tasks: 6 done, 0 running, 0 pending (0 with a checkpoint), 0 failed" st' || cat st
if sacct -n -X -j "$(cat A/slurm/job_id)" >/dev/null 2>&1; then
    # accounting: every array task COMPLETED, and status reports sacct's view
    check "sacct: 6 array tasks COMPLETED" '[ "$(sacct -n -P -X -j "$(cat A/slurm/job_id)" -o State | grep -c "^COMPLETED")" -eq 6 ]'
    check "status shows the sacct view" 'grep -q "(sacct): 6 COMPLETED" st' || cat st
else
    echo "sacct: no accounting on this cluster (no slurmdbd); the counts come from the task folders"
    check "status: the Slurm job has left the queue" 'grep -q "slurm job $(cat A/slurm/job_id) (squeue): no array tasks queued" st' || cat st
fi
"$UHPC" campaign collect A --out A/table.csv --quiet
check "Slurm table == local table" 'diff <(nowall L/table.csv) <(nowall A/table.csv)'

# scancel one running array task, SIGTERM another, then resubmit
"$UHPC" campaign submit K --max-parallel 2 --quiet
job=$(cat K/slurm/job_id)
# interrupt the first two tasks once each has written a fatigue checkpoint (mid-run)
for i in $(seq 300); do
    [ "$(ls K/tasks/*/fatigue.h5.run/checkpoint.h5 2>/dev/null | wc -l)" -ge 2 ] && break
    sleep 0.1
done
running=($(squeue -h -t R -j "$job" -o %i | head -2))
check "two array tasks running" '[ ${#running[@]} -eq 2 ]'
scancel "${running[0]}"
scancel --batch --signal=TERM "${running[1]}"
drain 45
"$UHPC" campaign status K > st
check "interrupted tasks left pending with a checkpoint" 'grep -qE "pending \([1-9]" st' || { cat st; cat K/slurm/*.out; }
"$UHPC" campaign submit K --max-parallel 2 --quiet; rc=$?
check "resubmit ok" '[ $rc -eq 0 ]'
drain 45
"$UHPC" campaign status K > st
check "after resubmit: all done" 'grep -q "6 tasks: 6 done" st' || cat st
"$UHPC" campaign collect K --out K/table.csv --quiet
check "cancelled + resubmitted table == local table" 'diff <(nowall L/table.csv) <(nowall K/table.csv)'
[ $fail -eq 0 ] || logs
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
