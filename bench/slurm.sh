#!/usr/bin/env bash
# The workflow on a real SLURM (issue 16): start a single-node SLURM on this machine, run the
# sample workflow (all + release) through profiles/slurm into OUT/slurm, run it locally (the
# default profile) into OUT/local, compare every published file byte for byte (the DuckDB index
# by motiondb.db.index.contents), print wall times and job counts, and stop the cluster.
#
#   bench/slurm.sh [OUT [KEY=VALUE...]]   (default tmp/slurm; VENV=.venv names the virtualenv)
#
# KEY=VALUE: more workflow config for both runs, as Snakemake's --config takes it (nested values
# are merged), e.g. bench/slurm.sh tmp/slurm-calibrated 'ik={calibrate: true}'.
#
# Needs root (it runs munged, slurmctld and slurmd) and Debian's SLURM and MUNGE, which it does
# not install: `apt-get install -y slurm-wlm munge`, as root. The daemons' key, state, logs and
# socket stay in OUT/cluster; slurm.conf goes to /etc/slurm/ (the plugin's job steps drop
# SLURM_CONF, so srun inside a job reads only the default path) and is removed at the end.
set -euo pipefail
cd "$(dirname "$0")/.."
die() { echo "bench/slurm.sh: $*" >&2; exit 2; }

[[ $EUID -eq 0 ]] || die "needs root: it starts munged, slurmctld and slurmd"
for tool in munged slurmctld slurmd sinfo srun squeue; do
    command -v "$tool" >/dev/null || die "$tool not found: apt-get install -y slurm-wlm munge (as root)"
done
VENV=${VENV:-.venv}
SNAKEMAKE=$VENV/bin/snakemake
[[ -x $SNAKEMAKE ]] || die "$SNAKEMAKE not found: make setup (or VENV=path/to/venv)"
OUT=$(realpath -m "${1:-tmp/slurm}")
CONFIG=("${@:2}")
RUN=$OUT/cluster
CONF=/etc/slurm/slurm.conf
pgrep -x slurmctld >/dev/null && die "a slurmctld is already running on this machine"
[[ -e $CONF ]] && die "$CONF exists: this machine has a SLURM of its own"
rm -rf "$OUT/local" "$OUT/slurm" "$RUN"
mkdir -p "$RUN/state" "$RUN/spool" "$RUN/jobs"
chmod 700 "$RUN"
# The release date is part of the archives: the same for both runs, even across midnight.
export SOURCE_DATE_EPOCH=${SOURCE_DATE_EPOCH:-$(date +%s)}

# --- the cluster: MUNGE with its own key and socket, one node with this machine's CPUs and memory
stop() {
    local daemon pid
    for daemon in slurmd slurmctld munged; do
        [[ -s $RUN/$daemon.pid ]] || continue
        pid=$(cat "$RUN/$daemon.pid")
        kill "$pid" 2>/dev/null || continue
        while kill -0 "$pid" 2>/dev/null; do sleep 0.2; done
    done
    rm -f "$CONF"
}
trap stop EXIT
head -c 1024 /dev/urandom >"$RUN/munge.key"
chmod 400 "$RUN/munge.key"
munged --force --socket="$RUN/munge.socket" --key-file="$RUN/munge.key" \
    --pid-file="$RUN/munged.pid" --log-file="$RUN/munged.log" --seed-file="$RUN/munged.seed"
mkdir -p "$(dirname "$CONF")"
cat >"$CONF" <<EOF
ClusterName=motiondb
SlurmctldHost=$(hostname -s)
SlurmUser=root
AuthType=auth/munge
AuthInfo=socket=$RUN/munge.socket
StateSaveLocation=$RUN/state
SlurmdSpoolDir=$RUN/spool
SlurmctldPidFile=$RUN/slurmctld.pid
SlurmdPidFile=$RUN/slurmd.pid
SlurmctldLogFile=$RUN/slurmctld.log
SlurmdLogFile=$RUN/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
# Memory requests are enforced: a job above its mem_mb is killed.
JobAcctGatherType=jobacct_gather/linux
JobAcctGatherFrequency=1
JobAcctGatherParams=OverMemoryKill
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/filetxt
JobCompLoc=$RUN/jobs.log
# No accounting database: squeue reports finished jobs for an hour.
MinJobAge=3600
ReturnToService=2
$(slurmd -C | head -1) State=UNKNOWN
PartitionName=main Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld
slurmd
for _ in $(seq 30); do
    [[ $(sinfo -h -o %t 2>/dev/null) == idle ]] && break
    sleep 1
done
sinfo
[[ $(sinfo -h -o %t) == idle ]] || die "the node did not come up: see $RUN/slurmd.log, slurmctld.log"
echo "srun hostname: $(srun -N1 -t 1 --mem 10 hostname)"

# --- the two runs, one after the other (never both at once)
run() {  # name, snakemake options...
    local name=$1 start
    shift
    start=$(date +%s%N)
    "$SNAKEMAKE" "$@" --config results="$OUT/$name" "${CONFIG[@]}" -- all release \
        >"$OUT/$name.log" 2>&1 \
        || die "the $name run failed: see $OUT/$name.log"
    echo "$name $(( ($(date +%s%N) - start) / 1000000 ))" >>"$OUT/times"
}
rm -f "$OUT/times"
run slurm --workflow-profile profiles/slurm --slurm-logdir "$RUN/jobs" \
    --slurm-status-command squeue --slurm-init-seconds-before-status-checks 5
run local
stop
trap - EXIT

# --- figures and the comparison
"$VENV/bin/python" - "$OUT" <<'EOF'
import filecmp
import json
import re
import sys
from pathlib import Path

from motiondb.db.index import contents
from motiondb.layout import Layout
from motiondb.web.site import state_path

out = Path(sys.argv[1])
times = dict(line.split() for line in (out / "times").read_text().splitlines())
for name in ("slurm", "local"):
    steps = re.findall(r"(\d+) of \d+ steps \(100%\) done", (out / f"{name}.log").read_text())
    print(f"{name}: {int(times[name]) / 1000:.0f} s wall, {steps[-1]} Snakemake jobs")
jobs = (out / "cluster" / "jobs.log").read_text().splitlines()
print(f"SLURM jobs of the workflow: {sum('Name=hostname ' not in job for job in jobs)}")
skip = {"logs", "benchmarks", ".motiondb.lock"}
# The incremental builds' own state names local paths and times: not compared.
state = Layout(".")
local_state = {Path(p) for p in (state.privacy_state, state.planning_state, state.tables_state,
                                 state.calibration_members, state_path(state.site))}


def reuse_record(path: Path) -> object:
    """A batch record or key file without what names the run's own raw files: the
    fingerprints (raw files by size and modification time) and the manifests' checksums."""
    def strip(value: object) -> object:
        if isinstance(value, dict):
            return {k: strip(v) for k, v in value.items()
                    if k not in ("fingerprint", "manifest.json")}
        return [strip(v) for v in value] if isinstance(value, list) else value
    return strip(json.loads(path.read_text()))



def trigger(path: Path) -> object:
    """A trigger file without the raw files' modification times (their sizes kept)."""
    def strip(value: object) -> object:
        if isinstance(value, dict):
            return {k: strip(v) for k, v in value.items()}
        if isinstance(value, list):
            stamp = value[1] if len(value) == 2 and isinstance(value[0], str) else None
            if isinstance(stamp, list) and all(isinstance(v, int) for v in stamp):
                return [value[0], stamp[:1]]  # [path, [size, mtime]]
            return [strip(v) for v in value]
        return value
    return strip(json.loads(path.read_text()))


local, slurm = out / "local", out / "slurm"
files = {p.relative_to(local) for p in local.rglob("*") if not p.is_dir()}
files |= {p.relative_to(slurm) for p in slurm.rglob("*") if not p.is_dir()}
files = sorted(f for f in files if f.parts[0] not in skip and f.name != ".motiondb.lock"
               and f not in local_state)
differ = []
for f in files:
    a, b = local / f, slurm / f
    if not (a.is_file() and b.is_file()):
        same = False
    elif f.suffix == ".duckdb":
        same = contents(a) == contents(b)
    elif f.name == "manifest.json":  # internal: names the raw files, in <results>/sample here
        same = a.read_text().replace(str(local), "") == b.read_text().replace(str(slurm), "")
    elif f.parts[:2] == ("batches", "triggers"):
        same = trigger(a) == trigger(b)
    elif f.suffix == ".key" or (f.parts[0] == "batches" and f.suffix == ".json"):
        same = reuse_record(a) == reuse_record(b)
    else:
        same = filecmp.cmp(a, b, shallow=False)
    if not same:
        differ.append(f)
print(f"compared {len(files)} files (index by contents, manifests but for the results folder "
      "they name, batch records and key files but for fingerprints and manifest checksums, "
      "trigger files but for the raw files' modification times; logs, benchmarks and the "
      "incremental builds' state left out): "
      f"{len(differ)} differ")
for f in differ:
    print(f"  differs: {f}")
sys.exit(1 if differ else 0)
EOF
