#!/usr/bin/env bash
# Two hosts over DDS on one machine: the robot side (plant + recorder) and the controller side (controller +
# trajectory) in two network namespaces joined by a veth pair, DDS discovering and talking over that link
# only (README "Running on two machines" is the same recipe on two real computers). Needs root (ip netns).
#
#   sudo scripts/two_hosts.sh [options]
#     --mode lockstep|realtime   the plant's mode (default lockstep: the run must equal simulate() bit for bit)
#     --duration S               simulated time [s] (default 0.3)
#     --h S                      sample period [s] (default: the scenario's; realtime runs scale the gains)
#     --scenario NAME            config/NAME.yaml (default ideal)
#     --delay-samples N          fault injection on the torque path: answers take effect N samples late
#                                (realtime only; the kernel has no netem, so the plant emulates the link delay)
#     --drop P                   fault injection: each torque answer is lost with probability P (seeded)
#     --rogue                    a third namespace on the same link runs a rogue torque publisher
#                                (python -m flexjoint_bench.rogue_torque, 900 N m on every sample)
#     --out DIR                  output folder (default results/two_hosts); DIR/bag, DIR/logs, DIR/summary.json
#     --print-profile ADDRESS PEER...  print the Fast DDS profile of a machine with ADDRESS talking to PEER(s)
#                                and exit (no root needed; for two real machines, README "Running on two machines")
#
# Addresses: 10.213.0.1 (robot side), 10.213.0.2 (controller side), 10.213.0.3 (rogue), private to these
# namespaces (FLEXJOINT_SUBNET=10.213.0 changes the first three bytes); ROS domain 232
# (FLEXJOINT_TWO_HOSTS_DOMAIN_ID), not the caller's. Each side gets its own Fast DDS profile
# (DIR/fastdds_<side>.xml): UDPv4 only on the link address (no shared memory: namespaces share /dev/shm, so SHM
# would bypass the link), the other side as initial peer, ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET. The interface
# counters of the veth ends and of each namespace's lo are written to DIR/summary.json; lo inside a namespace
# carries only that side's own traffic (plant <-> recorder, trajectory <-> controller), never the other side's.
# Namespaces and links are deleted on exit, also on failure or Ctrl-C (trap).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

# profile_xml ADDRESS PEER...: the Fast DDS profile of one side: UDPv4 on ADDRESS only (no shared memory),
# ADDRESS and the peers as initial peers, announcements every 0.25 s
profile_xml() {
  local address=$1 peer
  shift
  echo '<?xml version="1.0" encoding="UTF-8"?>'
  echo '<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"><profiles>'
  echo "  <transport_descriptors><transport_descriptor><transport_id>link</transport_id><type>UDPv4</type>"
  echo "    <interfaceWhiteList><address>$address</address></interfaceWhiteList>"
  echo "  </transport_descriptor></transport_descriptors>"
  echo '  <participant profile_name="flexjoint_two_hosts" is_default_profile="true"><rtps>'
  echo "    <userTransports><transport_id>link</transport_id></userTransports>"
  echo "    <useBuiltinTransports>false</useBuiltinTransports>"
  echo "    <builtin><discovery_config><leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement></discovery_config>"
  echo "      <initialPeersList>"
  for peer in "$address" "$@"; do echo "        <locator><udpv4><address>$peer</address></udpv4></locator>"; done
  echo "      </initialPeersList></builtin>"
  echo "  </rtps></participant>"
  # writers announce every 0.1 s (Fast DDS: 3 s), so that the acknowledgements the plant waits for at its end
  # and the repair of a datagram lost on the link come within 0.1 s
  echo '  <data_writer profile_name="flexjoint_two_hosts_writer" is_default_profile="true"><times>'
  echo "    <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>"
  echo "  </times></data_writer>"
  echo "</profiles></dds>"
}
mode=lockstep duration=0.3 h="" scenario=ideal delay=0 drop=0.0 rogue=0 out="$root/results/two_hosts"
while [ $# -gt 0 ]; do
  case $1 in
    --mode) mode=$2; shift 2 ;;
    --duration) duration=$2; shift 2 ;;
    --h) h=$2; shift 2 ;;
    --scenario) scenario=$2; shift 2 ;;
    --delay-samples) delay=$2; shift 2 ;;
    --drop) drop=$2; shift 2 ;;
    --rogue) rogue=1; shift ;;
    --out) out=$2; shift 2 ;;
    --print-profile) shift; profile_xml "$@"; exit 0 ;;
    -h | --help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    *) echo "[two_hosts] unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
log() { echo "[two_hosts] $*"; }
die() { echo "[two_hosts] $*" >&2; exit 1; }
[ "$(id -u)" = 0 ] || die "needs root: network namespaces (ip netns)"
command -v ip >/dev/null && ip netns list >/dev/null 2>&1 || die "ip netns is not available"
params="$root/config/$scenario.yaml"
[ -f "$params" ] || die "no scenario file $params"
as_double() { case $1 in *[.eE]* | *inf* | *nan*) echo "$1" ;; *) echo "$1.0" ;; esac; }
duration=$(as_double "$duration"); drop=$(as_double "$drop")

set +u
# shellcheck disable=SC1091
source "$root/scripts/env.sh"
set -u

subnet="${FLEXJOINT_SUBNET:-10.213.0}"
tag="fj$$"  # unique per run; interface names stay below 16 characters
ns_robot="$tag-robot" ns_ctrl="$tag-ctrl" ns_rogue="$tag-rogue"
if_robot="${tag}r0" if_ctrl="${tag}c0" if_rogue="${tag}x0"
ip_robot="$subnet.1" ip_ctrl="$subnet.2" ip_rogue="$subnet.3"
# the namespaces are private networks: no participant outside them can be reached, whatever the domain id.
# Not the caller's ROS_DOMAIN_ID: one that nothing else on this machine uses (the ids leased for tests and demos
# are 1..101), so that /dev/shm shows whether any participant of this run used shared memory
export ROS_DOMAIN_ID="${FLEXJOINT_TWO_HOSTS_DOMAIN_ID:-232}"
export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET
unset ROS_STATIC_PEERS

rm -rf "$out"
mkdir -p "$out/logs"
out="$(cd "$out" && pwd)"

declare -A pids=()
signal_node() { kill -s "$2" -- "-$1" 2>/dev/null || kill -s "$2" "$1" 2>/dev/null || true; }
alive() { kill -0 "$1" 2>/dev/null; }
stop_nodes() {  # SIGINT, then SIGKILL after 5 s
  local role deadline
  for role in "$@"; do [ -n "${pids[$role]:-}" ] && signal_node "${pids[$role]}" INT; done
  deadline=$(( $(date +%s) + 5 ))
  for role in "$@"; do
    while [ -n "${pids[$role]:-}" ] && alive "${pids[$role]}" && [ "$(date +%s)" -lt "$deadline" ]; do sleep 0.05; done
    if [ -n "${pids[$role]:-}" ] && alive "${pids[$role]}"; then log "$role still running: SIGKILL"; signal_node "${pids[$role]}" KILL; fi
    [ -n "${pids[$role]:-}" ] && { wait "${pids[$role]}" 2>/dev/null || true; }
    unset "pids[$role]"
  done
}
cleanup() {
  local rc=$?
  trap - EXIT INT TERM
  [ ${#pids[@]} -gt 0 ] && stop_nodes "${!pids[@]}"
  for ns in "$ns_robot" "$ns_ctrl" "$ns_rogue"; do ip netns del "$ns" 2>/dev/null || true; done  # links go too
  exit $rc
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# ---------------------------------------------------------------------------------------------- the link
ip netns add "$ns_robot"
ip netns add "$ns_ctrl"
ip link add "$if_robot" netns "$ns_robot" type veth peer name "$if_ctrl" netns "$ns_ctrl"
ip -n "$ns_robot" addr add "$ip_robot/24" dev "$if_robot"
ip -n "$ns_ctrl" addr add "$ip_ctrl/24" dev "$if_ctrl"
hosts=("$ns_robot:$if_robot" "$ns_ctrl:$if_ctrl")
if [ "$rogue" = 1 ]; then
  # a third machine on the same wire: a macvlan on the controller's end of the veth, moved to its own namespace
  ip netns add "$ns_rogue"
  ip -n "$ns_ctrl" link add link "$if_ctrl" name "$if_rogue" type macvlan mode bridge
  ip -n "$ns_ctrl" link set "$if_rogue" netns "$ns_rogue"
  ip -n "$ns_rogue" addr add "$ip_rogue/24" dev "$if_rogue"
  hosts+=("$ns_rogue:$if_rogue")
fi
for host in "${hosts[@]}"; do
  ip -n "${host%%:*}" link set lo up
  ip -n "${host%%:*}" link set "${host#*:}" up
  ip -n "${host%%:*}" route add 239.255.0.0/16 dev "${host#*:}"  # DDS discovery multicast on the link
done
log "link: $ns_robot $if_robot $ip_robot <-> $ns_ctrl $if_ctrl $ip_ctrl$([ "$rogue" = 1 ] && echo ", rogue $ns_rogue $if_rogue $ip_rogue")"

xml_robot="$out/fastdds_robot.xml" xml_ctrl="$out/fastdds_ctrl.xml" xml_rogue="$out/fastdds_rogue.xml"
profile_xml "$ip_robot" "$ip_ctrl" >"$xml_robot"
profile_xml "$ip_ctrl" "$ip_robot" >"$xml_ctrl"
profile_xml "$ip_rogue" "$ip_robot" >"$xml_rogue"

udp_errors() {  # NS: the namespace's UDP RcvbufErrors (datagrams dropped: a socket's receive buffer was full)
  ip netns exec "$1" awk '$1 == "Udp:" { if (seen) { print $col; exit } for (i = 2; i <= NF; i++) if ($i == "RcvbufErrors") col = i; seen = 1 }' /proc/net/snmp
}
counters() {  # JSON of the veth ends' and lo's counters
  local first=1 host ns dev
  printf '{'
  for host in "${hosts[@]}"; do
    ns=${host%%:*}
    for dev in "${host#*:}" lo; do
      [ $first = 1 ] || printf ','
      first=0
      printf '"%s/%s": {' "${ns#"$tag-"}" "$( [ "$dev" = lo ] && echo lo || echo link)"
      printf '"rx_bytes": %s, "tx_bytes": %s, "rx_packets": %s, "tx_packets": %s, "udp_rcvbuf_errors": %s}' \
        "$(ip netns exec "$ns" cat "/sys/class/net/$dev/statistics/rx_bytes")" \
        "$(ip netns exec "$ns" cat "/sys/class/net/$dev/statistics/tx_bytes")" \
        "$(ip netns exec "$ns" cat "/sys/class/net/$dev/statistics/rx_packets")" \
        "$(ip netns exec "$ns" cat "/sys/class/net/$dev/statistics/tx_packets")" "$(udp_errors "$ns")"
    done
  done
  printf '}'
}

# ---------------------------------------------------------------------------------------------- the nodes
# start_node ROLE NAMESPACE PROFILE CMD...: in the namespace, in its own process group, output to logs/ROLE.log
start_node() {
  local role=$1 ns=$2 xml=$3
  shift 3
  echo "$*" >"$out/logs/$role.log"
  ip netns exec "$ns" env FASTRTPS_DEFAULT_PROFILES_FILE="$xml" setsid "$@" >>"$out/logs/$role.log" 2>&1 </dev/null &
  pids[$role]=$!
  echo "${pids[$role]} $role" >>"$out/logs/pids"
}
exe() { echo "$root/ros2_ws/install/$1/lib/$1/$2"; }
# recorder_matched FILE TOPIC[=N]...: every TOPIC has N (default 1) matched publishers in the recorder's FILE
# ("<topic> <n>" lines), as in run_demo.sh
recorder_matched() {
  local file=$1 topic
  shift
  [ -f "$file" ] || return 1
  for topic in "$@"; do
    awk -v t="${topic%=*}" -v n="$([ "$topic" = "${topic%=*}" ] && echo 1 || echo "${topic#*=}")" \
      '$1 == t && $2 >= n { found = 1 } END { exit !found }' "$file" || return 1
  done
}
wait_for() {  # CONDITION DESCRIPTION ROLE...
  local condition=$1 what=$2 deadline=$(( $(date +%s) + 30 )) role
  shift 2
  until eval "$condition"; do
    for role in "$@"; do
      alive "${pids[$role]}" || { tail -n 5 "$out/logs/$role.log" >&2; die "$what: $role exited"; }
    done
    [ "$(date +%s)" -lt "$deadline" ] || die "$what: timeout (30 s)"
    sleep 0.05
  done
}

ros_args=(--ros-args --params-file "$params")
node_params=(-p "flexjoint_plant:duration_s:=$duration" -p "flexjoint_trajectory:duration_s:=$duration")
if [ -n "$h" ]; then
  h=$(as_double "$h")
  # the gains scale with h (alpha h, beta h fixed): the scenario's are for 1 ms
  read -r alpha beta < <(python -c "print(50 * 0.001 / $h, 600 * 0.001 / $h)")
  for node in flexjoint_plant flexjoint_controller flexjoint_trajectory; do node_params+=(-p "$node:h_s:=$h"); done
  node_params+=(-p "flexjoint_controller:gains.alpha_rad_s:=[$alpha]" -p "flexjoint_controller:gains.beta_rad_s:=[$beta]")
fi
topics=$(python -m flexjoint_ros.topics recorder-param)  # every topic of the loop
before=$(counters)

start_node recorder "$ns_robot" "$xml_robot" "$(exe flexjoint_bag recorder)" "${ros_args[@]}" \
  -p "output_dir:=$out/bag" -p "topics:=$topics" -p 'transient_local_topics:=["/flexjoint/trajectory"]' \
  -p "params_file:=$params" -p "scenario:=$scenario"
wait_for "[ -f '$out/bag.ready' ]" "recorder ready" recorder
start_node trajectory "$ns_ctrl" "$xml_ctrl" "$(exe flexjoint_controller trajectory_node)" "${ros_args[@]}" "${node_params[@]}"
start_node controller "$ns_ctrl" "$xml_ctrl" "$(exe flexjoint_controller controller_node)" "${ros_args[@]}" "${node_params[@]}"
wait_for "grep -q 'controller ready' '$out/logs/controller.log'" "controller received the trajectory" controller trajectory
torque_publishers=1
if [ "$rogue" = 1 ]; then
  start_node rogue "$ns_rogue" "$xml_rogue" python -m flexjoint_bench.rogue_torque
  torque_publishers=2  # the bag is to hold the rogue's commands too
fi
# the recorder (robot side) must have matched the other side's publishers across the link before sample 0;
# the plant waits for its own publishers to match the recorder (wait_for_recorder)
wait_for "recorder_matched '$out/bag.matched' /flexjoint/torque=$torque_publishers /flexjoint/controller_state \
  /flexjoint/reference /flexjoint/trajectory" "recorder matched the other side's publishers" controller trajectory recorder
start_node plant "$ns_robot" "$xml_robot" "$(exe flexjoint_plant plant_node)" "${ros_args[@]}" "${node_params[@]}" \
  -p "flexjoint_plant:mode:=$mode" -p flexjoint_plant:wait_for_subscribers:=1 -p flexjoint_plant:start_delay_s:=1.0 \
  -p flexjoint_plant:wait_for_recorder:=flexjoint_recorder -p flexjoint_plant:end_ack_timeout_s:=5.0 \
  -p "flexjoint_plant:fault.torque_delay_samples:=$delay" -p "flexjoint_plant:fault.drop_torque_probability:=$drop"
log "plant ($mode, $duration s) in $ns_robot; controller in $ns_ctrl$([ "$rogue" = 1 ] && echo "; rogue in $ns_rogue")"
set +e
wait "${pids[plant]}"
plant_status=$?
set -e
unset "pids[plant]"
sleep 1.0  # the recorder writes what it has queued
ls /dev/shm >"$out/logs/dev_shm.txt"  # while the other nodes run: Fast DDS SHM ports of this domain? (none)
roles=(controller trajectory recorder)
[ "$rogue" = 1 ] && roles=(rogue "${roles[@]}")
stop_nodes "${roles[@]}"
after=$(counters)
grep -E "done:|FAILED" "$out/logs/plant.log" | sed 's/^\[[A-Z]*\] \[[0-9.]*\] /  /' || true
[ "$plant_status" = 0 ] || die "the plant exited with status $plant_status (logs in $out/logs)"

python -m flexjoint_analysis.two_hosts_check --bag "$out/bag" --plant-log "$out/logs/plant.log" \
  --scenario "$scenario" --duration "$duration" --mode "$mode" ${h:+--h "$h"} \
  $([ "$rogue" = 1 ] && echo "--rogue-log $out/logs/rogue.log") \
  --counters-before "$before" --counters-after "$after" --domain "$ROS_DOMAIN_ID" \
  --shm-listing "$out/logs/dev_shm.txt" --summary "$out/summary.json"
