#!/usr/bin/env bash
# uhpc campaign submit through a real one-node Slurm started here (munged, a private MariaDB,
# slurmdbd, slurmctld, slurmd, all as root; proctrack/linuxproc, task/none: no systemd or cgroups
# needed). A 6-task campaign through the job array gives the table of `uhpc campaign run`, and
# sacct (the accounting that slurmdbd keeps in MariaDB) reports its 6 array tasks COMPLETED; a
# second one, with one array task cancelled (scancel) and one sent SIGTERM mid-run, resubmitted,
# gives the same table again, and sacct shows the cancelled task and the resubmitted tasks.
# Without the Slurm or MariaDB binaries or root: skipped (77), unless UHPC_REQUIRE_SLURM=1 (CI),
# then failed. Installed but not starting: failed, with the daemons' logs.
set -u
UHPC="$1"; T="$(mktemp -d)"; chmod 755 "$T"
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); return 1; fi; }
need_fail() {
    echo "cli_campaign_slurm: $1"
    if [ "${UHPC_REQUIRE_SLURM:-0}" = 1 ]; then rm -rf "$T"; exit 1; fi
    echo "cli_campaign_slurm: skipped (set UHPC_REQUIRE_SLURM=1 to make this a failure)"; rm -rf "$T"; exit 77
}
export PATH="$PATH:/usr/sbin"
for b in munged mungekey slurmctld slurmd sbatch squeue scancel sinfo sacct sacctmgr; do
    command -v $b >/dev/null || need_fail "$b not found (Debian packages munge, slurmctld, slurmd, slurm-client)"
done
for b in slurmdbd mariadbd mariadb-install-db mariadb; do
    command -v $b >/dev/null || need_fail "$b not found (Debian packages slurmdbd, mariadb-server)"
done
[ "$(id -u)" = 0 ] || need_fail "the daemons are started as root; running as uid $(id -u)"

S="$T/slurm"; mkdir -p "$S/spool" "$S/state" "$S/log"; chmod 700 "$S"
# the accounting database on a RAM file system where there is one: creating the system tables
# alone is some 800 synchronous writes (fdatasync), 9 s on a virtual disk against 2-3 s in RAM
DB="$S/db"
[ -d /dev/shm ] && [ -w /dev/shm ] && DB="$(mktemp -d /dev/shm/uhpc-slurmdb.XXXXXX)"
stamp() { date +%s.%N; }
within() { # within S CMD...: run CMD every 0.2 s until it succeeds, for at most S seconds
    local end=$((SECONDS + $1)); shift
    until "$@" >/dev/null 2>&1; do [ $SECONDS -lt $end ] || return 1; sleep 0.2; done
}
since() { awk -v a="$1" -v b="$(stamp)" 'BEGIN{printf "%.1f", b - a}'; }
pidof_() { [ -f "$S/$1.pid" ] && cat "$S/$1.pid" 2>/dev/null; }
halt() { # SIGTERM to the daemons named, together; each waited for (10 s, then SIGKILL)
    local p pid pids=() t=$(stamp)
    for p in "$@"; do pid=$(pidof_ $p) && kill "$pid" 2>/dev/null && pids+=("$p:$pid"); done
    for p in "${pids[@]}"; do
        pid=${p#*:}
        within 10 eval "! kill -0 $pid" ||
            { echo "cli_campaign_slurm: ${p%%:*} ($pid) still running after 10 s: killed"; kill -9 "$pid"; }
    done
    [ ${#pids[@]} -eq 0 ] || echo "stop: ${pids[*]%%:*} $(since $t) s"
}
stop() { # no job, process, socket, port or database left behind, also after a failure
    # the local campaign, where a start-up failed beside it: its uhpc (which stops its runs), then it
    [ -n "${lpid:-}" ] && { kill $(ps -o pid= --ppid "$lpid") "$lpid" 2>/dev/null; wait "$lpid"; }
    if pidof_ slurmctld >/dev/null && [ -n "$(squeue -h -o %i 2>/dev/null)" ]; then
        scancel --quiet --user=root 2>/dev/null
        within 20 eval '[ -z "$(squeue -h -o %i)" ]' || echo "cli_campaign_slurm: jobs still queued at the end"
    fi
    halt slurmctld slurmd
    halt slurmdbd mariadbd munged
    rm -rf "$T" "$DB"
}
trap stop EXIT
trap "exit 1" INT TERM
logs() { for f in "$S"/munged.log "$S"/log/*.log; do [ -f "$f" ] && { echo "---- $f"; tail -n 40 "$f"; }; done; }
die() { logs; echo "FAIL: $1"; exit 1; }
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
# the local reference campaign runs while the daemons start (most of their start-up is waiting)
ts=$(stamp)
("$UHPC" campaign run L --jobs 2 --quiet && "$UHPC" campaign collect L --out L/table.csv --quiet
 echo "local reference campaign (run --jobs 2, collect) beside the start-up: $(since $ts) s") &
lpid=$!

ts=$(stamp)
mungekey --create --keyfile="$S/munge.key" --force >/dev/null 2>&1 && chmod 600 "$S/munge.key"
munged --force --socket="$S/munge.sock" --key-file="$S/munge.key" --pid-file="$S/munged.pid" \
    --log-file="$S/munged.log" --seed-file="$S/munged.seed" || die "munged did not start"
echo "start-up: munged $(since $ts) s"

# a private MariaDB on a socket of this folder, no network
ts=$(stamp)
dbopt="--innodb-buffer-pool-size=16M --innodb-log-file-size=4M --skip-log-bin"
mariadb-install-db --no-defaults --datadir="$DB" --user=root --auth-root-authentication-method=socket \
    --skip-test-db --skip-name-resolve $dbopt > "$S/log/mariadb-install-db.log" 2>&1 \
    || die "mariadb-install-db could not create the database in $DB"
echo "start-up: mariadb-install-db $(since $ts) s"
ts=$(stamp)
sock="$S/mysql.sock"
mariadbd --no-defaults --datadir="$DB" --socket="$sock" --skip-networking --user=root \
    --pid-file="$S/mariadbd.pid" --log-error="$S/log/mariadbd.log" $dbopt 2>> "$S/log/mariadbd.log" &
echo $! > "$S/mariadbd.pid" # (it writes the same there once up: stop() needs it before)
sql() { mariadb --no-defaults --socket="$sock" -u root -N -B -e "$1"; }
within 30 sql 'select 1' || die "mariadbd did not answer on $sock within 30 s"
dbpass=$(od -An -N12 -tx1 /dev/urandom | tr -d ' \n')
sql "create database slurm_acct_db; create user 'slurm'@'localhost' identified by '$dbpass';
     grant all on slurm_acct_db.* to 'slurm'@'localhost';" || die "could not create slurm_acct_db and its user"
echo "start-up: mariadbd $(since $ts) s"

H=$(hostname -s)
# ports of this test run (slurmctld, slurmd, slurmdbd), away from a system Slurm's 6817-6819,
# the first of three free ones from one that depends on the process id
inuse() { (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }
port=$((40000 + ($$ % 6000) * 3))
while inuse $port || inuse $((port + 1)) || inuse $((port + 2)); do port=$((port + 3)); done
cat > "$S/slurmdbd.conf" <<CONF
AuthType=auth/munge
AuthInfo=socket=$S/munge.sock
DbdHost=localhost
DbdPort=$((port + 2))
SlurmUser=root
PidFile=$S/slurmdbd.pid
LogFile=$S/log/slurmdbd.log
StorageType=accounting_storage/mysql
StorageHost=localhost
StorageUser=slurm
StoragePass=$dbpass
StorageLoc=slurm_acct_db
CONF
chmod 600 "$S/slurmdbd.conf"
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
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=localhost
AccountingStoragePort=$((port + 2))
# the munge socket for the connections to slurmdbd (AuthInfo's is for slurmctld's)
AccountingStoragePass=$S/munge.sock
JobCompType=jobcomp/none
ReturnToService=2
InactiveLimit=0
MinJobAge=30
KillWait=10
NodeName=$H CPUs=$(nproc) State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$S/slurm.conf" # slurmdbd reads slurmdbd.conf beside it
# slurmdbd reaches MariaDB through its socket (libmariadb's MYSQL_UNIX_PORT for "localhost")
ts=$(stamp)
MYSQL_UNIX_PORT="$sock" slurmdbd || die "slurmdbd did not start"
within 30 sacctmgr -n list cluster || die "slurmdbd did not answer sacctmgr within 30 s"
sacctmgr -i add cluster uhpctest >/dev/null || die "sacctmgr could not register the cluster uhpctest"
echo "start-up: slurmdbd (its schema) and the cluster $(since $ts) s"
ts=$(stamp)
slurmctld -f "$SLURM_CONF" && slurmd -f "$SLURM_CONF" || die "slurm daemons did not start"
idle() { sinfo -h -o %t | grep -q idle; }
within 30 idle || die "the Slurm node did not become idle within 30 s"
echo "start-up: slurmctld, slurmd to an idle node $(since $ts) s"
pass=$((pass+1))

# sacct's states of a job's array tasks, one a line ("CANCELLED by 0" -> CANCELLED)
acct() { sacct -n -P -X -j "$1" -o State 2>/dev/null | cut -d' ' -f1; }
ended() { # job $1 has $2 array tasks in sacct, each in a final state
    local st; st=$(acct "$1")
    [ "$(grep -c . <<< "$st")" -eq "$2" ] &&
        ! grep -qvE '^(COMPLETED|CANCELLED|FAILED|TIMEOUT|OUT_OF_MEMORY|NODE_FAIL|PREEMPTED|BOOT_FAIL|DEADLINE)$' <<< "$st"
}
acct_wait() { # wait (at most $3 s) until sacct lists the $2 array tasks of job $1 as ended
    within "$3" ended "$1" "$2" && return 0
    echo "sacct -j $1 after $3 s:"; sacct -P -X -j "$1" -o JobID,State,ExitCode; return 1
}
nowall() { awk -F, 'NR==1{for(i=1;i<=NF;i++) if($i=="wall_s") w=i} {s=""; for(i=1;i<=NF;i++) if(i!=w) s=s (s==""?"":",") $i; print s}' "$1"; }

wait $lpid; lpid=
check "local reference campaign" '[ -f L/table.csv ] && [ $(wc -l < L/table.csv) -eq 7 ]'

t0=$(stamp)
"$UHPC" campaign submit A --max-parallel 2 --quiet; rc=$?
check "submit: job id written" '[ $rc -eq 0 ] && [ -s A/slurm/job_id ]'
ja=$(cat A/slurm/job_id)
echo "submit: $(since $t0) s"
"$UHPC" campaign status A > st0
grep "slurm job" st0
check "status names the Slurm job and its queued tasks" 'grep -qE "slurm job $ja \((squeue|sacct)\): [0-9]+ (PENDING|RUNNING)" st0' || cat st0
acct_wait "$ja" 6 60; rc=$?
check "sacct: the 6-task array ended within 60 s" '[ $rc -eq 0 ]'
echo "6-task campaign through Slurm, submit to sacct's last COMPLETED: $(since $t0) s"
check "sacct: 6 array tasks COMPLETED" '[ "$(acct "$ja" | grep -c "^COMPLETED$")" -eq 6 ] && [ "$(acct "$ja" | wc -l)" -eq 6 ]' || sacct -P -X -j "$ja" -o JobID,State,ExitCode
"$UHPC" campaign status A > st
check "status after Slurm: all done, from the task folders" 'grep -q "6 tasks: 6 done, 0 running, 0 pending (0 with a checkpoint), 0 failed" st' || cat st
check "status shows the sacct view" 'grep -q "slurm job $ja (sacct): 6 COMPLETED$" st' || cat st
"$UHPC" campaign status A --json > st.json
check "status --json: source sacct, 6 COMPLETED" 'python3 -c "import json,sys; s=json.load(open(\"st.json\"))[\"slurm\"]; sys.exit(not (s[\"source\"]==\"sacct\" and s[\"states\"]=={\"COMPLETED\": 6}))"' || cat st.json
"$UHPC" campaign collect A --out A/table.csv --quiet
check "Slurm table == local table" 'diff <(nowall L/table.csv) <(nowall A/table.csv)'

# scancel one running array task, SIGTERM another, then resubmit
t0=$(stamp)
# The interrupt races the tasks' last steps: on a fast machine both signalled tasks can be done
# before the signals land, which leaves nothing to resume; then the scenario is repeated on a
# fresh plan of K (at most three attempts), the checks below unchanged.
for attempt in 1 2 3; do
    "$UHPC" campaign submit K --max-parallel 2 --quiet
    job=$(cat K/slurm/job_id)
    # interrupt two running tasks once two have written a fatigue checkpoint (mid-run)
    midrun() {
        [ "$(ls K/tasks/*/fatigue.h5.run/checkpoint.h5 2>/dev/null | wc -l)" -ge 2 ] &&
            [ "$(squeue -h -t R -j "$job" -o %i | wc -l)" -ge 2 ]
    }
    within 60 midrun
    running=($(squeue -h -t R -j "$job" -o %i | head -2))
    # on a loaded machine two tasks may not be running at once within the wait: the array is
    # cancelled and the scenario repeated like the race above
    if [ ${#running[@]} -ne 2 ] && [ $attempt -lt 3 ]; then
        echo "attempt $attempt: ${#running[@]} array tasks running mid-run within 60 s; K planned again"
        scancel "$job"; acct_wait "$job" 6 60
        rm -rf K && "$UHPC" campaign plan c.json --out K --quiet
        continue
    fi
    check "two array tasks running" '[ ${#running[@]} -eq 2 ]'
    scancel "${running[0]:-}"
    scancel --batch --signal=TERM "${running[1]:-}"
    acct_wait "$job" 6 60; rc=$?
    check "sacct: the interrupted array ended within 60 s" '[ $rc -eq 0 ]'
    "$UHPC" campaign status K > st
    "$UHPC" campaign status K --json > st.json
    # a task's state in its folder (done, pending, ...), by array index
    tstate() { python3 -c 'import json,sys; print(next(t["state"] for t in json.load(open("st.json"))["task_states"] if t["index"] == int(sys.argv[1])))' "$1"; }
    s0=$(tstate "${running[0]#*_}"); s1=$(tstate "${running[1]#*_}")
    echo "interrupted tasks: ${running[0]:-} (scancel) $s0, ${running[1]:-} (SIGTERM) $s1 in their folders"
    # a signal in a task's last steps can come after its done.json: such a task is done, the others
    # stop with a checkpoint (pending); Slurm accounts a scancel as CANCELLED either way, and the
    # SIGTERM'd task's exit status: 130 after a checkpoint, FAILED (Slurm 22.05 shows that exit as
    # ExitCode 2:0, as it does `sbatch --wrap "exit 130"`), 0 when done, COMPLETED
    nd=0; np=0; for x in "$s0" "$s1"; do [ "$x" = done ] && nd=$((nd + 1)); [ "$x" = pending ] && np=$((np + 1)); done
    [ $np -ge 1 ] && break
    [ $attempt -lt 3 ] || break
    echo "attempt $attempt: both interrupted tasks had finished before the signals; K planned again"
    rm -rf K && "$UHPC" campaign plan c.json --out K --quiet
done
check "at least one interrupted task left pending with a checkpoint, the other done" '[ $np -ge 1 ] && [ $((nd + np)) -eq 2 ] && grep -q "6 tasks: $((4 + nd)) done, 0 running, $np pending ($np with a checkpoint), 0 failed" st' || { cat st; cat K/slurm/*.out; }
check "sacct: the scancelled task ${running[0]:-} CANCELLED" '[ "$(acct "${running[0]:-}")" = CANCELLED ]' || sacct -P -X -j "$job" -o JobID,State,ExitCode
x1=$([ "$s1" = pending ] && echo FAILED || echo COMPLETED)
check "sacct: the task sent SIGTERM, ${running[1]:-} ($s1), $x1" '[ "$(acct "${running[1]:-}")" = $x1 ]' ||
    { sacct -P -j "$job" -o JobID,State,ExitCode; cat "K/slurm/task-${running[1]#*_}.out"; }
p1=$([ "$s1" = pending ] && echo 1 || echo 0); nc=$((5 - p1))
check "sacct: $nc tasks of the interrupted array COMPLETED" '[ "$(acct "$job" | grep -c "^COMPLETED$")" -eq $nc ]' || sacct -P -X -j "$job" -o JobID,State,ExitCode
check "status shows the interrupted array's sacct view" 'l=$(grep "slurm job $job (sacct):" st) && grep -q " $nc COMPLETED" <<< "$l" && grep -q " 1 CANCELLED" <<< "$l" && { [ $p1 = 0 ] || grep -q " 1 FAILED" <<< "$l"; }' || cat st
npend=$(sed -n 's/.* \([0-9]*\) pending (.*/\1/p' st)
"$UHPC" campaign submit K --max-parallel 2 --quiet; rc=$?
jr=$(cat K/slurm/job_id)
check "resubmit ok, a new job" '[ $rc -eq 0 ] && [ "$jr" != "$job" ]'
acct_wait "$jr" "${npend:-0}" 60; rc=$?
check "sacct: the resubmitted array ended within 60 s" '[ $rc -eq 0 ]'
check "sacct: the resubmitted array's $npend tasks COMPLETED" '[ "${npend:-0}" -ge 1 ] && [ "$(acct "$jr" | grep -c "^COMPLETED$")" -eq "$npend" ] && [ "$(acct "$jr" | wc -l)" -eq "$npend" ]' || sacct -P -X -j "$jr" -o JobID,State,ExitCode
check "sacct still shows the first array's CANCELLED task" '[ "$(acct "${running[0]:-}")" = CANCELLED ]'
"$UHPC" campaign status K > st
check "after resubmit: all done" 'grep -q "6 tasks: 6 done, 0 running, 0 pending (0 with a checkpoint), 0 failed" st' || cat st
check "status shows the resubmitted array's sacct view" 'grep -q "slurm job $jr (sacct): $npend COMPLETED$" st' || cat st
"$UHPC" campaign collect K --out K/table.csv --quiet
echo "interrupted campaign (submit, scancel + SIGTERM, resubmit, collect): $(since $t0) s"
check "cancelled + resubmitted table == local table" 'diff <(nowall L/table.csv) <(nowall K/table.csv)'
[ $fail -eq 0 ] || logs
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
