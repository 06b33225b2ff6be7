#!/usr/bin/env bash
# local-slurm.sh — a throw-away, single-node SLURM cluster on this machine, for tests.
#
#   scripts/local-slurm.sh up [--accounting] [--timeout SECONDS]
#   scripts/local-slurm.sh down
#   scripts/local-slurm.sh status
#
# up      Installs Debian's SLURM packages if they are missing, writes a one-node
#         /etc/slurm/slurm.conf for this machine (CPUs from nproc, RealMemory below
#         `free -m`, loopback only), starts munged, slurmctld and slurmd by hand (no
#         systemd needed) and waits until `sinfo` shows the node idle.
#         --accounting also installs and starts MariaDB (unix socket only) and slurmdbd,
#         so that `sacct` works. Without it, jobs are recorded by squeue/`scontrol show
#         job` (MinJobAge is 2 h) and in the job-completion log
#         /var/log/slurm/jobcomp.log.
# down    Cancels every job, waits for the queue to drain, then stops the daemons by
#         their PID files.
# status  Shows the daemons, the node and the queue. Exit 0 if the cluster is up, 3 if
#         it is (partly) down.
#
# Idempotent: `up` on a running cluster only re-checks it (it restarts the daemons if
# the configuration changed); `down` on a stopped cluster does nothing; stale PID files
# from killed daemons are detected and removed. Needs root. Exits non-zero with a
# message on any failure.
#
# It refuses to overwrite an /etc/slurm/slurm.conf that it did not write itself (a real
# cluster's), unless LOCAL_SLURM_FORCE=1.
set -euo pipefail

PROG=local-slurm
MARKER="# Written by eelpipe scripts/local-slurm.sh"
CONF_DIR=/etc/slurm
CONF=$CONF_DIR/slurm.conf
DBD_CONF=$CONF_DIR/slurmdbd.conf
LOG_DIR=/var/log/slurm
STATE_DIR=/var/lib/slurm
NODE=localhost
PARTITION=debug
MUNGE_PID=/run/munge/munged.pid
CTLD_PID=/run/slurmctld.pid
SLURMD_PID=/run/slurmd.pid
DBD_PID=/run/slurmdbd.pid
MYSQL_DIR=/run/mysqld
MYSQL_PID=$MYSQL_DIR/mysqld.pid
MYSQL_SOCK=$MYSQL_DIR/mysqld.sock
DB_PASS=eelpipe-local-slurm
PACKAGES=(slurmctld slurmd slurm-client munge)
ACCT_PACKAGES=(slurmdbd mariadb-server)

T0=$(date +%s.%N)
die() { printf '[%s] ERROR: %s\n' "$PROG" "$*" >&2; exit 1; }
elapsed() { awk -v a="$1" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }'; }
say() { printf '[%s %6ss] %s\n' "$PROG" "$(elapsed "$T0")" "$*"; }

usage() { sed -n '2,6p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }

# --- process helpers -----------------------------------------------------------------

# pid_of FILE NAME: print the PID in FILE if that process is alive and is NAME.
pid_of() {
    local file=$1 name=$2 pid comm stat
    [[ -s $file ]] || return 1
    pid=$({ tr -dc '0-9' <"$file"; } 2>/dev/null) || return 1
    [[ -n $pid ]] || return 1
    read -r stat comm < <(ps -o stat=,comm= -p "$pid" 2>/dev/null) || return 1
    [[ $comm == "$name" && $stat != Z* ]] || return 1
    echo "$pid"
}

# clean_stale FILE NAME: remove FILE if it does not name a live NAME process.
clean_stale() {
    local file=$1 name=$2
    if [[ -e $file ]] && ! pid_of "$file" "$name" >/dev/null; then
        say "removing stale PID file $file"
        rm -f "$file"
    fi
}

# stop_daemon FILE NAME: SIGTERM the process in FILE, wait up to 15 s, then SIGKILL.
stop_daemon() {
    local file=$1 name=$2 pid i
    if pid=$(pid_of "$file" "$name"); then
        kill -TERM "$pid" 2>/dev/null || true
        for ((i = 0; i < 150; i++)); do
            pid_of "$file" "$name" >/dev/null || break
            sleep 0.1
        done
        if pid_of "$file" "$name" >/dev/null; then
            say "$name (pid $pid) ignored SIGTERM for 15 s; sending SIGKILL"
            kill -KILL "$pid" 2>/dev/null || true
            sleep 0.5
        fi
        say "stopped $name (pid $pid)"
    fi
    rm -f "$file"
}

need_root() { [[ $(id -u) == 0 ]] || die "must run as root (it installs packages and starts daemons)"; }

ctld_responds() { timeout 10 scontrol ping 2>/dev/null | grep -q 'is UP'; }

# --- install -------------------------------------------------------------------------

install_packages() {
    local want=("${PACKAGES[@]}") missing=() p t
    [[ ${ACCOUNTING:-0} == 1 ]] && want+=("${ACCT_PACKAGES[@]}")
    for p in "${want[@]}"; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
    done
    if ((${#missing[@]} == 0)); then
        say "packages already installed: ${want[*]}"
        return
    fi
    t=$(date +%s.%N)
    say "installing: ${missing[*]} (apt-get update + install, no recommends)"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq || die "apt-get update failed"
    apt-get install -y -qq --no-install-recommends "${missing[@]}" >/tmp/local-slurm-apt.log 2>&1 ||
        { tail -30 /tmp/local-slurm-apt.log >&2; die "apt-get install ${missing[*]} failed (log: /tmp/local-slurm-apt.log)"; }
    say "apt install took $(elapsed "$t") s"
}

# --- configuration -------------------------------------------------------------------

write_conf() {
    local cpus mem_total real_mem acct_lines tmp
    # GNU nproc obeys OMP_NUM_THREADS/OMP_THREAD_LIMIT (set to 1 by many test and job
    # environments): drop them to count the CPUs this machine really offers.
    cpus=$(env -u OMP_NUM_THREADS -u OMP_THREAD_LIMIT nproc)
    mem_total=$(free -m | awk '/^Mem:/ { print $2 }')
    [[ -n $mem_total ]] || die "cannot read total memory from 'free -m'"
    # Stay below what slurmd detects (slurmd refuses a node that claims more) — 95 %.
    real_mem=$((mem_total * 95 / 100))
    if [[ ${ACCOUNTING:-0} == 1 ]]; then
        acct_lines=$'AccountingStorageType=accounting_storage/slurmdbd\nAccountingStorageHost=localhost'
    else
        acct_lines='AccountingStorageType=accounting_storage/none'
    fi
    tmp=$(mktemp)
    cat >"$tmp" <<EOF
$MARKER — single-node test cluster.
# Regenerated on every 'up'; do not edit.
ClusterName=eelpipe
SlurmctldHost=$NODE
SlurmUser=slurm
AuthType=auth/munge
CommunicationParameters=NoCtldInAddrAny,NoInAddrAny
MailProg=/bin/true
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/affinity
ReturnToService=2
SlurmctldPidFile=$CTLD_PID
SlurmdPidFile=$SLURMD_PID
SlurmdSpoolDir=$STATE_DIR/slurmd
StateSaveLocation=$STATE_DIR/slurmctld
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
DefMemPerCPU=100
# Keep finished jobs visible to squeue / scontrol for 2 h (Snakemake polls with squeue).
MinJobAge=7200
$acct_lines
JobCompType=jobcomp/filetxt
JobCompLoc=$LOG_DIR/jobcomp.log
JobAcctGatherType=jobacct_gather/none
SlurmctldDebug=info
SlurmctldLogFile=$LOG_DIR/slurmctld.log
SlurmdDebug=info
SlurmdLogFile=$LOG_DIR/slurmd.log
NodeName=$NODE NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$real_mem State=UNKNOWN
PartitionName=$PARTITION Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
    if [[ -e $CONF ]] && ! grep -qF "$MARKER" "$CONF" && [[ ${LOCAL_SLURM_FORCE:-0} != 1 ]]; then
        rm -f "$tmp"
        die "$CONF exists and was not written by this script; refusing to overwrite it (LOCAL_SLURM_FORCE=1 to override)"
    fi
    mkdir -p "$CONF_DIR"
    if [[ -e $CONF ]] && cmp -s "$tmp" "$CONF"; then
        rm -f "$tmp"
        CONF_CHANGED=0
    else
        install -m 644 "$tmp" "$CONF"
        rm -f "$tmp"
        CONF_CHANGED=1
        say "wrote $CONF (CPUs=$cpus RealMemory=$real_mem MB, accounting=${ACCOUNTING:-0})"
    fi
}

write_dbd_conf() {
    local tmp
    tmp=$(mktemp)
    cat >"$tmp" <<EOF
$MARKER
AuthType=auth/munge
DbdHost=localhost
DbdAddr=127.0.0.1
SlurmUser=slurm
PidFile=$DBD_PID
LogFile=$LOG_DIR/slurmdbd.log
DebugLevel=info
StorageType=accounting_storage/mysql
StorageHost=localhost
StorageLoc=slurm_acct_db
StorageUser=slurm
StoragePass=$DB_PASS
EOF
    install -m 600 -o slurm -g slurm "$tmp" "$DBD_CONF"
    rm -f "$tmp"
}

prepare_dirs() {
    id slurm >/dev/null 2>&1 || die "user 'slurm' does not exist (package slurm-wlm-basic-plugins should create it)"
    id munge >/dev/null 2>&1 || die "user 'munge' does not exist (package munge should create it)"
    install -d -o slurm -g slurm "$LOG_DIR" "$STATE_DIR" "$STATE_DIR/slurmctld"
    install -d "$STATE_DIR/slurmd"
    install -d -o munge -g munge -m 755 /run/munge
    if [[ ! -s /etc/munge/munge.key ]]; then
        say "creating /etc/munge/munge.key"
        install -d -o munge -g munge -m 700 /etc/munge
        dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key status=none
        chown munge:munge /etc/munge/munge.key
        chmod 400 /etc/munge/munge.key
    fi
}

# --- start ---------------------------------------------------------------------------

start_munge() {
    clean_stale "$MUNGE_PID" munged
    if pid_of "$MUNGE_PID" munged >/dev/null; then
        say "munged already running (pid $(pid_of "$MUNGE_PID" munged))"
    else
        # --force: take over a stale socket left by a killed munged.
        runuser -u munge -- /usr/sbin/munged --force ||
            die "munged failed to start (see /var/log/munge/munged.log)"
        say "started munged"
    fi
    local i
    for ((i = 0; i < 50; i++)); do
        timeout 5 munge -n 2>/dev/null | timeout 5 unmunge >/dev/null 2>&1 && return
        sleep 0.1
    done
    die "munge does not work: 'munge -n | unmunge' fails (see /var/log/munge/munged.log)"
}

start_mariadb() {
    install -d -o mysql -g mysql "$MYSQL_DIR"
    clean_stale "$MYSQL_PID" mariadbd
    if ! pid_of "$MYSQL_PID" mariadbd >/dev/null; then
        if [[ ! -d /var/lib/mysql/mysql ]]; then
            say "initialising MariaDB data directory"
            mariadb-install-db --user=mysql --datadir=/var/lib/mysql >/tmp/local-slurm-mariadb-init.log 2>&1 ||
                die "mariadb-install-db failed (log: /tmp/local-slurm-mariadb-init.log)"
        fi
        # mariadbd does not daemonize: detach it. Socket only, no TCP.
        setsid /usr/sbin/mariadbd --user=mysql --skip-networking --socket="$MYSQL_SOCK" \
            --pid-file="$MYSQL_PID" --log-error="$LOG_DIR/mariadb.log" </dev/null >/dev/null 2>&1 &
        say "started mariadbd"
    else
        say "mariadbd already running"
    fi
    local i
    for ((i = 0; i < 300; i++)); do
        mariadb --socket="$MYSQL_SOCK" -e 'SELECT 1' >/dev/null 2>&1 && break
        sleep 0.1
    done
    mariadb --socket="$MYSQL_SOCK" -e 'SELECT 1' >/dev/null 2>&1 ||
        die "MariaDB did not come up within 30 s (log: $LOG_DIR/mariadb.log)"
    mariadb --socket="$MYSQL_SOCK" -e "CREATE USER IF NOT EXISTS 'slurm'@'localhost' IDENTIFIED BY '$DB_PASS';
        GRANT ALL ON slurm_acct_db.* TO 'slurm'@'localhost'; FLUSH PRIVILEGES;" ||
        die "could not create the MariaDB user for slurmdbd"
}

start_slurmdbd() {
    clean_stale "$DBD_PID" slurmdbd
    if ! pid_of "$DBD_PID" slurmdbd >/dev/null; then
        slurmdbd || die "slurmdbd failed to start (log: $LOG_DIR/slurmdbd.log)"
        say "started slurmdbd"
    fi
    local i
    for ((i = 0; i < 300; i++)); do
        sacctmgr -n -P list cluster >/dev/null 2>&1 && return
        sleep 0.1
    done
    tail -20 "$LOG_DIR/slurmdbd.log" >&2 || true
    die "slurmdbd does not answer sacctmgr within 30 s (log: $LOG_DIR/slurmdbd.log)"
}

start_slurm() {
    local fresh=0 i
    clean_stale "$CTLD_PID" slurmctld
    clean_stale "$SLURMD_PID" slurmd
    if ! pid_of "$CTLD_PID" slurmctld >/dev/null; then
        # -c: start from a clean state. Jobs saved by an earlier, uncleanly stopped
        # controller belong to nobody now and would keep the node busy (or down)
        # until Slurm gives up on them. (Job IDs keep counting.)
        slurmctld -c || die "slurmctld failed to start (log: $LOG_DIR/slurmctld.log)"
        fresh=1
        say "started slurmctld"
    else
        say "slurmctld already running (pid $(pid_of "$CTLD_PID" slurmctld))"
    fi
    for ((i = 0; i < 300; i++)); do
        ctld_responds && break
        sleep 0.1
    done
    if ! ctld_responds; then
        tail -20 "$LOG_DIR/slurmctld.log" >&2 || true
        die "slurmctld does not answer 'scontrol ping' within 30 s (log: $LOG_DIR/slurmctld.log)"
    fi
    if ! pid_of "$SLURMD_PID" slurmd >/dev/null; then
        slurmd -N "$NODE" || die "slurmd failed to start (log: $LOG_DIR/slurmd.log)"
        say "started slurmd"
    else
        say "slurmd already running (pid $(pid_of "$SLURMD_PID" slurmd))"
    fi
    FRESH=$fresh
}

wait_idle() {
    local timeout=$1 t state i
    t=$(date +%s.%N)
    for ((i = 0; i < timeout * 5; i++)); do
        state=$(sinfo -h -n "$NODE" -o %t 2>/dev/null | head -1 || true)
        case $state in
            idle) say "node $NODE is idle after $(elapsed "$t") s"; return ;;
            mix | alloc | comp)
                # Only a cluster that was already running may be busy (with someone's jobs).
                if ((!FRESH)); then say "node $NODE is up and busy ($state)"; return; fi ;;
            down* | drain* | drng*)
                # e.g. the node was marked down in the saved state of an earlier run.
                ((i % 25 == 0)) && scontrol update nodename="$NODE" state=resume 2>/dev/null || true ;;
        esac
        sleep 0.2
    done
    {
        echo "--- sinfo"; sinfo -N -l 2>&1 || true
        echo "--- scontrol show node"; scontrol show node "$NODE" 2>&1 || true
        echo "--- squeue"; squeue 2>&1 || true
        echo "--- tail $LOG_DIR/slurmctld.log"; tail -15 "$LOG_DIR/slurmctld.log" 2>&1 || true
        echo "--- tail $LOG_DIR/slurmd.log"; tail -15 "$LOG_DIR/slurmd.log" 2>&1 || true
    } >&2
    die "node $NODE not idle within $timeout s (state: '${state:-unknown}')"
}

cmd_up() {
    need_root
    local timeout=60
    ACCOUNTING=0
    while (($#)); do
        case $1 in
            --accounting) ACCOUNTING=1 ;;
            --timeout) timeout=${2:?--timeout needs a value}; shift ;;
            *) usage ;;
        esac
        shift
    done
    say "up: accounting=$ACCOUNTING"
    install_packages
    prepare_dirs
    write_conf
    if ((CONF_CHANGED)) && { pid_of "$CTLD_PID" slurmctld || pid_of "$SLURMD_PID" slurmd; } >/dev/null; then
        say "configuration changed: restarting the running cluster"
        stop_cluster
    fi
    start_munge
    if ((ACCOUNTING)); then
        write_dbd_conf
        start_mariadb
        start_slurmdbd
    fi
    start_slurm
    wait_idle "$timeout"
    say "cluster up in $(elapsed "$T0") s: $(sinfo -h -o '%P %D node(s) %c CPUs %m MB %t' | head -1)"
}

# --- stop ----------------------------------------------------------------------------

stop_cluster() {
    local jobs i
    if command -v squeue >/dev/null && ctld_responds; then
        jobs=$(squeue -h -o %i 2>/dev/null | tr '\n' ' ')
        if [[ -n ${jobs// /} ]]; then
            say "cancelling jobs: $jobs"
            # shellcheck disable=SC2086
            scancel $jobs || true
            for ((i = 0; i < 300; i++)); do
                [[ -z $(squeue -h -o %i 2>/dev/null) ]] && break
                sleep 0.2
            done
            if [[ -n $(squeue -h -o %i 2>/dev/null) ]]; then
                squeue >&2 || true
                say "WARNING: queue not empty after 60 s; stopping the daemons anyway"
            else
                say "queue drained"
            fi
        fi
    fi
    # Stopping slurmd does not kill running job steps, hence the scancel above.
    stop_daemon "$SLURMD_PID" slurmd
    stop_daemon "$CTLD_PID" slurmctld
    stop_daemon "$DBD_PID" slurmdbd
    stop_daemon "$MYSQL_PID" mariadbd
}

cmd_down() {
    need_root
    (($# == 0)) || usage
    say "down"
    stop_cluster
    stop_daemon "$MUNGE_PID" munged
    local left
    left=$(pgrep -x slurmstepd | tr '\n' ' ' || true)
    [[ -z $left ]] || say "WARNING: slurmstepd processes still running: $left"
    say "cluster down in $(elapsed "$T0") s"
}

cmd_status() {
    local rc=0 d
    for d in "$MUNGE_PID munged" "$CTLD_PID slurmctld" "$SLURMD_PID slurmd" "$DBD_PID slurmdbd" "$MYSQL_PID mariadbd"; do
        set -- $d
        if pid_of "$1" "$2" >/dev/null; then
            echo "$2: running (pid $(pid_of "$1" "$2"))"
        else
            echo "$2: not running"
            case $2 in munged | slurmctld | slurmd) rc=3 ;; esac
        fi
    done
    if command -v sinfo >/dev/null && ((rc == 0)) && ctld_responds; then
        sinfo -N -o '%N %P %t %c CPUs %m MB'
        squeue --states=all -o '%.8i %.10P %.30j %.10T %.10M %R'
    fi
    return $rc
}

case ${1:-} in
    up) shift; cmd_up "$@" ;;
    down) shift; cmd_down "$@" ;;
    status) shift; cmd_status "$@" ;;
    *) usage ;;
esac
