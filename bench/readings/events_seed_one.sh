#!/usr/bin/env bash
# events_seed_one.sh U T EVENTS PERIOD DT SEED DELTA MAX_CYCLES LIMIT_S: one run of events_seeds.sh
# (reading cap.keep_force.current x 0.01168; a run cut at LIMIT_S reports the cycles it finished)
U=$1; T=$2; ev=$3; per=$4; dt=$5; s=$6; d=$7; mc=$8; lim=$9
tag=${ev}_${per}_${dt}_s${s}_d${d}
cat > $T/$tag.json <<J
{"damping": 0.3, "dt": $dt, "threads": 1,
 "model": {"softening": "cap", "shrink": "keep_force", "damage_base": "current", "stress_scale": 0.01168, "events": "$ev"},
 "bond": {"binder": {"delta_n": $d, "delta_s": $d}, "itz": {"delta_n": $d, "delta_s": $d}},
 "static": {"platen_speed": 1.0, "max_strain": 0.012, "stop_fraction": 0.8},
 "fatigue": {"reference_strength": "static", "s_upper": 0.8, "s_lower": 0.05,
             "cycle_period_s": $per, "max_cycles": $mc},
 "output": {"peak_snapshots": false, "snapshot_fractions": false, "checkpoint_every": 0}}
J
t0=$(date +%s)
timeout -s INT $lim $U run $T/u$s.h5 --out $T/$tag.h5 --protocol fatigue --params $T/$tag.json --device cpu --quiet --json > $T/$tag.out 2> $T/$tag.err
rc=$?
nf=$(grep -o '"cycles_to_failure": -\?[0-9]*' $T/$tag.out | awk '{print $2}')
cd=$(grep -o '"cycles_done": [0-9]*' $T/$tag.out | awk '{print $2}')
if [ $rc -ne 0 ]; then cd=">$(h5dump -H -d /driver/cy_cycle $T/$tag.h5.run/checkpoint.h5 2>/dev/null | grep -o 'SIMPLE { ( [0-9]*' | grep -o '[0-9]*$')"; nf=cut; fi
echo "$ev period $per dt $dt seed $s delta $d: N_f $nf cycles_done $cd rc $rc wall $(( $(date +%s) - t0 )) s" >> $T/results.txt
