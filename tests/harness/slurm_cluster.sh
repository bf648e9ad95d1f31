#!/bin/bash
# A throw-away single-node Slurm (munged + slurmctld + slurmd) for the tests labelled `slurm`
# (`bvhopt batch --slurm`), in a folder of its own, without systemd.
#
#   tests/harness/slurm_cluster.sh start DIR   # DIR new or empty; writes DIR/env
#   . DIR/env                                  # exports SLURM_CONF (sbatch, scontrol need it)
#   tests/harness/slurm_cluster.sh stop DIR    # kills everything of this cluster, removes DIR
#
# start prints nothing on success; on failure it says why on stderr, stops what it started and
# keeps DIR (its log/ folder) for inspection. Missing programs (slurmctld, slurmd, sbatch,
# sinfo, munged, munge) mean "skip" (exit 77, what CTest reads as skipped) unless CI=true,
# where a test that cannot run is a failure because CI installs them (.ci/packages.txt).
#
# Why the settings: SchedulerParameters=batch_sched_delay=0 starts array tasks at once (the
# default may wait seconds) and MinJobAge=5 keeps `sbatch --wait` polling every 2 s (a larger
# value backs off to 8 and 32 s). The daemons and the jobs run as the calling user (root on
# CI; any other user works too). Every address is 127.0.0.1, so no DNS or /etc/hosts entry is
# needed. The ports come from DIR's path (two clusters in different folders rarely clash), with
# a few tries when taken.
# Job steps (slurmstepd) leave the daemons' sessions; stop finds them by SLURM_CONF in their
# environment. There is no slurmdbd, so no sacct: callers learn results from their own files.
set -euo pipefail

SKIP=77

die() {
    echo "slurm_cluster.sh: $*" >&2
    exit 1
}

need_programs() {
    local missing="" p
    for p in slurmctld slurmd sbatch sinfo munged munge; do
        command -v "$p" >/dev/null 2>&1 || PATH="$PATH:/usr/sbin:/sbin" command -v "$p" \
            >/dev/null 2>&1 || missing="$missing $p"
    done
    [ -z "$missing" ] && return 0
    if [ "${CI:-}" = true ]; then
        die "not installed:$missing (CI=true: install slurmctld slurmd slurm-client munge)"
    fi
    echo "slurm_cluster.sh: skipped: not installed:$missing" \
        "(apt-get install slurmctld slurmd slurm-client munge)" >&2
    exit $SKIP
}

port_free() { # a connect that fails means nobody listens
    ! (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null
}

# Two free ports, from a hash of DIR, tried a few times.
pick_ports() {
    local h tries
    h=$(printf '%s' "$1" | cksum | cut -d' ' -f1)
    for tries in 0 1 2 3 4 5 6 7; do
        # even ports in 20000..31998: below Linux's ephemeral range (32768 and up)
        CTLD_PORT=$((20000 + (h + tries * 7919) % 6000 * 2))
        SLURMD_PORT=$((CTLD_PORT + 1))
        if port_free "$CTLD_PORT" && port_free "$SLURMD_PORT"; then
            return 0
        fi
    done
    die "no free port pair found near $CTLD_PORT (8 tries)"
}

write_conf() { # base user node host ncpu
    local base=$1 user=$2 node=$3 host=$4 ncpu=$5 m=$1/munge
    cat >"$base/slurm.conf" <<EOF
ClusterName=fixture
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$m/munge.sock
StateSaveLocation=$base/state
SlurmdSpoolDir=$base/spool
SlurmctldPidFile=$base/run/slurmctld.pid
SlurmdPidFile=$base/run/slurmd.pid
SlurmctldLogFile=$base/log/slurmctld.log
SlurmdLogFile=$base/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
PlugStackConfig=$base/plugstack.conf
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
ReturnToService=2
SchedulerType=sched/backfill
SchedulerParameters=batch_sched_delay=0
MinJobAge=5
SlurmdTimeout=30
InactiveLimit=0
KillWait=5
MailProg=/bin/true
NodeName=$node NodeAddr=127.0.0.1 NodeHostname=$host CPUs=$ncpu State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
    : >"$base/plugstack.conf"
}

start_munge() { # base
    local m=$1/munge
    dd if=/dev/urandom of="$m/munge.key" bs=1024 count=1 status=none
    chmod 0400 "$m/munge.key"
    # munged forks into the background and returns once its socket is up.
    munged --force --key-file="$m/munge.key" --socket="$m/munge.sock" \
        --pid-file="$m/munged.pid" --log-file="$m/munged.log" --seed-file="$m/munged.seed" \
        --origin=127.0.0.1 || die "munged did not start (see $m/munged.log)"
    munge -n -S "$m/munge.sock" | unmunge -S "$m/munge.sock" >/dev/null ||
        die "munge does not answer on $m/munge.sock"
}

wait_idle() { # base node
    local base=$1 node=$2 st="" f
    for _ in $(seq 300); do # up to about 30 s
        for f in slurmctld slurmd; do
            if ! kill -0 "$(cat "$base/run/$f.bgpid")" 2>/dev/null; then
                tail -n 20 "$base/log/$f.log" "$base/log/$f.out" >&2 2>/dev/null || true
                die "$f exited during start-up (logs in $base/log)"
            fi
        done
        st=$(sinfo -h -n "$node" -o '%t' 2>/dev/null || true)
        [ "$st" = idle ] && return 0
        sleep 0.1
    done
    tail -n 20 "$base"/log/*.log >&2 || true
    die "the node did not become idle within 30 s (state '$st'; logs in $base/log)"
}

on_start_exit() {
    local rc=$?
    if [ "$rc" != 0 ]; then
        cmd_stop "$STARTING" --keep || true
    fi
}

cmd_start() {
    local base=${1:?usage: slurm_cluster.sh start DIR}
    need_programs
    export PATH="$PATH:/usr/sbin:/sbin"
    mkdir -p "$base"
    base=$(cd "$base" && pwd -P)
    [ -z "$(ls -A "$base")" ] || die "$base is not empty (a cluster already there?)"
    chmod 0755 "$base"
    # On any failure: stop whatever was started, keep the folder (its logs).
    STARTING=$base
    trap on_start_exit EXIT
    local host node user
    host=$(hostname -s) # SlurmctldHost must name this machine
    node=$host
    user=$(id -un)
    mkdir -p "$base"/{state,spool,log,run,munge}
    pick_ports "$base"
    start_munge "$base"
    write_conf "$base" "$user" "$node" "$host" "$(nproc)"
    export SLURM_CONF=$base/slurm.conf
    echo "export SLURM_CONF=$SLURM_CONF" >"$base/env"
    setsid slurmctld -D -i -f "$SLURM_CONF" </dev/null >"$base/log/slurmctld.out" 2>&1 &
    echo $! >"$base/run/slurmctld.bgpid"
    setsid slurmd -D -N "$node" -f "$SLURM_CONF" </dev/null >"$base/log/slurmd.out" 2>&1 &
    echo $! >"$base/run/slurmd.bgpid"
    wait_idle "$base" "$node"
    trap - EXIT
}

# The pids of this cluster: its daemons (DIR on their command line), the job steps of its
# slurmd (SLURM_CONF=DIR/slurm.conf in their environment) and everything in their sessions
# (slurmscriptd, job scripts and their children).
cluster_pids() { # base
    local base=$1 d p sids="" s
    for d in /proc/[0-9]*; do
        p=${d#/proc/}
        case $(cat "$d/comm" 2>/dev/null) in
            munged | slurmctld | slurmd)
                tr '\0' ' ' 2>/dev/null <"$d/cmdline" | grep -qF -- "$base/" || continue
                ;;
            slurmstepd)
                tr '\0' '\n' 2>/dev/null <"$d/environ" |
                    grep -qxF -- "SLURM_CONF=$base/slurm.conf" || continue
                ;;
            *) continue ;;
        esac
        echo "$p"
        sids="$sids $(ps -o sid= -p "$p" 2>/dev/null || true)"
    done
    for s in $sids; do
        if [ "$s" -gt 1 ]; then
            ps -o pid= -s "$s" 2>/dev/null || true
        fi
    done
}

gone() { # the pid no longer exists, or is a zombie waiting to be reaped
    local st
    st=$(sed 's/.*) //' "/proc/$1/stat" 2>/dev/null) || return 0
    st=${st%% *}
    [ -z "$st" ] || [ "$st" = Z ] || [ "$st" = X ]
}

# SIGKILL: the cluster's state is thrown away, so nothing needs a clean shutdown.
cmd_stop() {
    local base=${1:?usage: slurm_cluster.sh stop DIR [--keep]} keep=${2:-} pids all alive p
    base=$(realpath -m "$base") # DIR may be gone already: the processes are found in /proc
    pids=$(cluster_pids "$base" | sort -u)
    all=$pids
    for _ in 1 2 3; do
        [ -n "$pids" ] || break
        # shellcheck disable=SC2086
        kill -KILL $pids 2>/dev/null || true
        all="$all $pids"
        for _ in $(seq 100); do # until they are really gone (frees the ports), <= 5 s
            alive=""
            for p in $all; do gone "$p" || alive="$alive $p"; done
            [ -z "$alive" ] && break
            sleep 0.05
        done
        pids=$(cluster_pids "$base" | sort -u)
    done
    alive=""
    for p in $all $pids; do gone "$p" || alive="$alive $p"; done
    [ "$keep" = --keep ] || rm -rf "$base"
    [ -z "$alive" ] || die "still alive after SIGKILL:$alive"
}

case "${1:-}" in
    start) cmd_start "${2:-}" ;;
    stop) cmd_stop "${2:-}" "${3:-}" ;;
    *)
        echo "usage: slurm_cluster.sh start DIR | stop DIR [--keep]" >&2
        exit 2
        ;;
esac
