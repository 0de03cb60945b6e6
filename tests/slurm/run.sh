#!/usr/bin/env bash
# A real Slurm: a one-node cluster on localhost (munged, slurmctld, slurmd, with a
# generated slurm.conf in a temporary directory), a sweep submitted as a 4-task job array
# through deploy/slurm/sweep.sbatch, merged, and compared with the unsharded sweep.
#
#   tests/slurm/run.sh [--install]
#
# Needs root (slurmd runs jobs as the submitting user; SlurmUser=root). With --install,
# installs Debian's slurm-wlm and munge when missing. Stops the daemons it started (by
# pid) on exit, also on failure.
set -euo pipefail
cd "$(dirname "$0")/../.."
repo=$(pwd)
suite=slurm

install=0
[[ ${1:-} == --install ]] && install=1

missing=()
for c in munged slurmctld slurmd sbatch squeue sinfo scontrol; do
    command -v "$c" >/dev/null 2>&1 || missing+=("$c")
done
if ((${#missing[@]})); then
    if ((install == 0)); then
        echo "SKIP $suite: missing ${missing[*]} (Debian packages slurm-wlm, munge); rerun with --install"
        exit 77
    fi
    if [[ $EUID -ne 0 ]]; then
        echo "SKIP $suite: installing slurm-wlm and munge needs root"
        exit 77
    fi
    export DEBIAN_FRONTEND=noninteractive
    timeout 900 apt-get -o DPkg::Lock::Timeout=600 update
    timeout 900 apt-get -o DPkg::Lock::Timeout=600 install -y --no-install-recommends \
        slurm-wlm munge
fi
if [[ $EUID -ne 0 ]]; then
    echo "SKIP $suite: missing root (slurmd and SlurmUser=root need it)"
    exit 77
fi

passed=0
failed=0
ok() { echo "ok - $1"; passed=$((passed + 1)); }
not_ok() { echo "not ok - $1"; failed=$((failed + 1)); }
finish() { echo "$suite: $passed passed, $failed failed"; }

tmp=$(mktemp -d /tmp/amca-slurm.XXXXXX)
chmod 711 "$tmp"
pids=()
cleanup() {
    local rc=$?
    if ((${#pids[@]})) && [[ -n ${SLURM_CONF:-} ]] && [[ -n ${job:-} ]]; then
        timeout 10 scancel "$job" >/dev/null 2>&1 || true
    fi
    # Stop what we started, by pid, newest first; wait, then force.
    for ((i = ${#pids[@]} - 1; i >= 0; i--)); do
        kill "${pids[i]}" 2>/dev/null || true
    done
    for p in "${pids[@]}"; do
        for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
        kill -9 "$p" 2>/dev/null || true
    done
    if ((rc != 0 && failed == 0)); then
        echo "not ok - the suite stopped early (exit $rc); logs in $tmp" >&2
        failed=$((failed + 1))
        for f in "$tmp"/log/*.log; do
            [[ -f $f ]] && { echo "--- $f"; tail -n 20 "$f"; } >&2
        done
    fi
    if ((failed == 0)); then rm -rf "$tmp"; else echo "logs kept in $tmp" >&2; fi
    finish
    ((failed == 0)) && exit 0 || exit 1
}
trap cleanup EXIT

# Wait up to $1 seconds for the command after it to succeed.
wait_for() {
    local secs=$1
    shift
    local end=$((SECONDS + secs))
    until "$@" >/dev/null 2>&1; do
        ((SECONDS < end)) || return 1
        sleep 0.5
    done
}

free_port() {
    local p
    for _ in $(seq 100); do
        p=$((20000 + RANDOM % 30000))
        if ! (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null; then
            echo "$p"
            return
        fi
    done
    return 1
}

echo "# building the CLI (release)"
timeout 1800 cargo build --release -p amca-cli --quiet
export AMCA_BIN="$(bash "$repo/tests/target-dir.sh")/release/amca"

mkdir -p "$tmp"/{munge,state,spool,log,run,out}
chmod 755 "$tmp/munge"

# munge: a fresh key and our own socket, so no system munged is touched.
dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$tmp/munge/munge.key"
munged --foreground --force \
    --socket="$tmp/munge/munge.socket" --key-file="$tmp/munge/munge.key" \
    --pid-file="$tmp/run/munged.pid" --log-file="$tmp/log/munged.log" \
    --seed-file="$tmp/munge/munged.seed" >"$tmp/log/munged.out" 2>&1 &
pids+=($!)
if wait_for 20 test -S "$tmp/munge/munge.socket"; then ok "munged started"; else not_ok "munged started"; exit 1; fi

cpus=$(nproc)
mem_mb=$(awk '/MemTotal/ { printf "%d", $2 / 1024 * 0.9 }' /proc/meminfo)
ctld_port=$(free_port)
slurmd_port=$(free_port)
export SLURM_CONF="$tmp/slurm.conf"
cat >"$SLURM_CONF" <<CONF
ClusterName=amcatest
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$tmp/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/run/slurmctld.pid
SlurmdPidFile=$tmp/run/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SwitchType=switch/none
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SlurmdParameters=config_overrides
ReturnToService=2
MailProg=/bin/true
PropagateResourceLimits=NONE
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
KillWait=5
MinJobAge=300
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF

slurmctld -D -c -f "$SLURM_CONF" >"$tmp/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -N localhost -f "$SLURM_CONF" >"$tmp/log/slurmd.out" 2>&1 &
pids+=($!)

node_idle() { [[ $(timeout 5 sinfo -h -n localhost -o %t 2>/dev/null) == idle* ]]; }
if wait_for 60 node_idle; then
    ok "slurmctld and slurmd up, node localhost idle ($cpus CPUs, $mem_mb MB)"
else
    not_ok "node localhost idle (sinfo: $(timeout 5 sinfo -h -o '%t %E' 2>&1 || true))"
    exit 1
fi

# A sweep of 30 runs: two variants, a grid axis, random draws.
cat >"$tmp/sweep.toml" <<TOML
base = "$repo/scenarios/paper.toml"
seed = 11
samples = 5
set = ["task.duration=1.0", "noise.pixel_sigma=0.2"]
[[variant]]
name = "amca"
[[variant]]
name = "pd"
set = ["controller.kind=pd-gravity"]
[[vary]]
path = "calibration.phi_error"
values = [-0.1, 0.0, 0.1]
[[vary]]
path = "robot.payload"
uniform = [0.0, 1.0]
TOML

out="$tmp/out"
job=$(timeout 30 sbatch --parsable --array=1-4 --output="$tmp/log/task-%A_%a.out" \
    --chdir="$tmp" "$repo/deploy/slurm/sweep.sbatch" "$tmp/sweep.toml" "$out")
job=${job%%;*}
if [[ $job =~ ^[0-9]+$ ]]; then ok "submitted job array $job (4 tasks)"; else not_ok "sbatch: $job"; exit 1; fi

queue_empty() { [[ -z $(timeout 5 squeue -h -j "$job" 2>/dev/null) ]]; }
if wait_for 300 queue_empty; then ok "job array $job finished"; else not_ok "job array $job finished in 300 s"; exit 1; fi

complete=0
for k in 1 2 3 4; do
    if grep -q '"complete": true' "$out/shard-$k/manifest.json" 2>/dev/null; then
        complete=$((complete + 1))
    else
        echo "--- task $k:" >&2
        cat "$tmp"/log/task-"${job}_$k".out >&2 || true
    fi
done
if ((complete == 4)); then ok "4 shards complete"; else not_ok "$complete of 4 shards complete"; fi

if timeout 120 "$AMCA_BIN" merge "$out"/shard-* --out "$out/merged" >/dev/null &&
    timeout 300 "$AMCA_BIN" sweep "$tmp/sweep.toml" --out "$out/whole" >/dev/null; then
    ok "merged the shards and ran the unsharded sweep"
else
    not_ok "merge or unsharded sweep"
fi
if cmp -s "$out/merged/runs.csv" "$out/whole/runs.csv" && [[ $(wc -l <"$out/whole/runs.csv") == 31 ]]; then
    ok "merged runs.csv is byte for byte the unsharded one (30 runs)"
else
    not_ok "merged runs.csv differs from the unsharded one"
fi
if cmp -s "$out/merged/summary.md" "$out/whole/summary.md"; then
    ok "merged summary.md is the unsharded one"
else
    not_ok "merged summary.md differs"
fi

# Rerunning one task (as after a failure) with AMCA_SHARDS keeps its rows.
job=$(timeout 30 sbatch --parsable --array=3 --export=ALL,AMCA_SHARDS=4 \
    --output="$tmp/log/rerun-%A_%a.out" --chdir="$tmp" \
    "$repo/deploy/slurm/sweep.sbatch" "$tmp/sweep.toml" "$out")
job=${job%%;*}
if wait_for 120 queue_empty && grep -q "0 run in" "$tmp"/log/rerun-"${job}"_3.out &&
    cmp -s "$out/shard-3/runs.csv" <(timeout 120 "$AMCA_BIN" sweep "$tmp/sweep.toml" --shard 3/4 --out "$tmp/check3" >/dev/null && cat "$tmp/check3/runs.csv"); then
    ok "a rerun task (--array=3, AMCA_SHARDS=4) resumes and keeps its rows"
else
    not_ok "rerun of task 3"
    cat "$tmp"/log/rerun-"${job}"_3.out >&2 || true
fi
job=
