#!/usr/bin/env bash
# A local Redis Cluster for the tests, the benchmark and users: 3 masters and 3 replicas on
# 127.0.0.1, on free ports, everything (configs, logs, nodes.conf) under DIR.
#   scripts/redis-cluster.sh start DIR      start; prints the nodes (HOST:PORT,...), also in DIR/nodes
#   scripts/redis-cluster.sh stop DIR       stop every node, remove nothing
#   scripts/redis-cluster.sh kill DIR PORT  kill -9 one node (a fail-over drill)
#   scripts/redis-cluster.sh restart DIR PORT   start that node again; it rejoins (as a replica
#                                           when its replica took over)
#   scripts/redis-cluster.sh wait DIR       until every node agrees the cluster is ok and
#                                           every replica is in sync
#   scripts/redis-cluster.sh status DIR     CLUSTER NODES of the first node that answers
# REDIS_NODE_TIMEOUT (ms, default 1000) is cluster-node-timeout: how long a silent master
# waits before its replica takes over.
# Exit code 77 when redis-server or redis-cli is not installed (Debian: redis-server,
# redis-tools), so tests can skip saying why.
set -euo pipefail

cmd=${1:-}
dir=${2:-}
if [ -z "$cmd" ] || [ -z "$dir" ]; then
  sed -n '2,15p' "$0" >&2
  exit 2
fi
for tool in redis-server redis-cli; do
  if ! command -v "$tool" >/dev/null 2>&1; then
    echo "redis-cluster: $tool is not installed (apt-get install redis-server redis-tools)" >&2
    exit 77
  fi
done
PY=/usr/bin/python3
TIMEOUT=${REDIS_CLUSTER_TIMEOUT:-60}

ports() { tr ',' '\n' <"$dir/nodes" | sed 's/.*://'; }

start_node() {  # PORT
  redis-server "$dir/$1/redis.conf"
}

wait_ready() {
  local deadline=$((SECONDS + TIMEOUT)) p ok
  while :; do
    ok=1
    for p in $(ports); do
      info=$(redis-cli -p "$p" cluster info 2>/dev/null || true)
      echo "$info" | grep -q '^cluster_state:ok' || ok=0
      echo "$info" | grep -q '^cluster_known_nodes:6' || ok=0
      repl=$(redis-cli -p "$p" info replication 2>/dev/null || true)
      if echo "$repl" | grep -q '^role:slave'; then
        echo "$repl" | grep -q '^master_link_status:up' || ok=0
        echo "$repl" | grep -q '^master_sync_in_progress:0' || ok=0
      fi
    done
    [ "$ok" = 1 ] && return 0
    if [ $SECONDS -ge $deadline ]; then
      echo "redis-cluster: not ready after ${TIMEOUT}s (logs in $dir/*/redis.log)" >&2
      return 1
    fi
    sleep 0.2
  done
}

case "$cmd" in
  start)
    mkdir -p "$dir"
    dir=$(cd "$dir" && pwd)
    if [ -f "$dir/nodes" ]; then
      echo "redis-cluster: $dir already holds a cluster (stop it, or use another folder)" >&2
      exit 1
    fi
    # Six ports whose cluster bus ports (port + 10000) are free too.
    mapfile -t P < <("$PY" - <<'PYEOF'
import random, socket
def free(p):
    s = socket.socket()
    try:
        s.bind(("127.0.0.1", p)); return True
    except OSError:
        return False
    finally:
        s.close()
found = []
for p in random.sample(range(20000, 30000), 2000):
    if free(p) and free(p + 10000):
        found.append(p)
    if len(found) == 6:
        break
print("\n".join(map(str, found)))
PYEOF
)
    nodes=""
    for p in "${P[@]}"; do
      mkdir -p "$dir/$p"
      cat >"$dir/$p/redis.conf" <<CONF
port $p
bind 127.0.0.1
protected-mode no
daemonize yes
dir $dir/$p
pidfile $dir/$p/redis.pid
logfile $dir/$p/redis.log
cluster-enabled yes
cluster-config-file nodes.conf
cluster-node-timeout ${REDIS_NODE_TIMEOUT:-1000}
cluster-replica-validity-factor 0
cluster-require-full-coverage no
appendonly no
save ""
repl-diskless-sync yes
repl-diskless-sync-delay 0
repl-backlog-size 64mb
client-output-buffer-limit replica 0 0 0
CONF
      start_node "$p"
      nodes="$nodes${nodes:+,}127.0.0.1:$p"
    done
    echo "$nodes" >"$dir/nodes"
    # Wait for every node to accept connections, then make the cluster.
    for p in "${P[@]}"; do
      for _ in $(seq 1 100); do redis-cli -p "$p" ping >/dev/null 2>&1 && break; sleep 0.1; done
    done
    redis-cli --cluster create $(echo "$nodes" | tr ',' ' ') --cluster-replicas 1 --cluster-yes \
      >"$dir/create.log" 2>&1 || { cat "$dir/create.log" >&2; exit 1; }
    wait_ready
    echo "$nodes"
    ;;
  stop)
    [ -f "$dir/nodes" ] || exit 0
    for p in $(ports); do
      if [ -f "$dir/$p/redis.pid" ]; then
        pid=$(cat "$dir/$p/redis.pid")
        kill -9 "$pid" 2>/dev/null || true
        rm -f "$dir/$p/redis.pid"
      fi
    done
    rm -f "$dir/nodes"
    ;;
  kill)
    p=${3:?port}
    pid=$(cat "$dir/$p/redis.pid")
    kill -9 "$pid"
    rm -f "$dir/$p/redis.pid"
    ;;
  restart)
    p=${3:?port}
    start_node "$p"
    ;;
  wait)
    wait_ready
    ;;
  status)
    for p in $(ports); do redis-cli -p "$p" cluster nodes 2>/dev/null && break; done
    ;;
  *)
    echo "redis-cluster: unknown command '$cmd' (start, stop, kill, restart, wait, status)" >&2
    exit 2
    ;;
esac
