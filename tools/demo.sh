#!/usr/bin/env bash
# The paonav demo (tools/dev demo): the whole system on the simulated scenario.
#
#   tools/demo.sh BUILD_DIR [--scenario FILE] [--size WxH] [--encoding jpeg|raw]
#                           [--fusion mekf|paper] [--keep]
#
# Starts paonav-tracker (simulated camera), paonav-marker (simulated BNO055 and
# GPIO), paonavd and paonav-web (the browser display, its address printed;
# port $PAONAV_WEB_PORT, default 8080, or a free one) on free loopback ports with a generated config and a
# temporary state directory, all on one timeline (--sim-epoch a few seconds
# ahead). Then it drives the surgical workflow through the `paonav` CLI at the
# scenario's phase times: calibrate during the calibration poses, register
# during `registration`, track during `attach`; shows the live angles beside
# the ground truth and, at the scenario's end, prints the summary (mean
# absolute and maximum error of radiographic inclination and anteversion
# against the truth while live, time in each mode) and exits 0.
#
# Ctrl-C stops everything at any time; the children never outlive the demo
# (they are stopped on exit and get SIGTERM if the demo itself dies).
set -euo pipefail
PAONAV_DEMO_START="${PAONAV_DEMO_START:-$(date +%s)}"

die() { printf 'paonav demo: %s\n' "$*" >&2; exit 1; }
say() { printf '\033[1m==> %s\033[0m\n' "$*" >&2; }

[ $# -ge 1 ] || die "usage: tools/demo.sh BUILD_DIR [--scenario FILE] [--size WxH] [--encoding jpeg|raw] [--fusion F] [--keep]"
build="$(cd "$1" && pwd)" || die "no build directory $1"
shift
scenario="" size="1280x720" encoding="jpeg" fusion="mekf" keep=0
while [ $# -gt 0 ]; do
  case "$1" in
    --scenario) scenario="$(realpath "$2")"; shift 2 ;;
    --size) size="$2"; shift 2 ;;
    --encoding) encoding="$2"; shift 2 ;;
    --fusion) fusion="$2"; shift 2 ;;
    --keep) keep=1; shift ;;
    -h|--help) sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) die "unknown option $1 (see --help)" ;;
  esac
done

tracker_bin="$build/firmware-tracker/paonav-tracker"
marker_bin="$build/firmware-marker/paonav-marker"
daemon_bin="$build/host/daemon/paonavd"
cli_bin="$build/tools/cli/paonav"
scen_bin="$build/tools/scenario/paonav-scenario"
web_bin="$build/tools/web/paonav-web"
missing=()
for b in "$tracker_bin" "$marker_bin" "$daemon_bin" "$cli_bin" "$scen_bin" "$web_bin"; do
  [ -x "$b" ] || missing+=("${b#"$build"/}")
done
if [ ${#missing[@]} -gt 0 ]; then
  die "cannot run: not built in $build: ${missing[*]}"
fi
# Debian's interpreter when there is one: a version manager's shim on PATH
# costs a second a call on a loaded machine, and the workflow steps are timed.
py=python3
[ -x /usr/bin/python3 ] && py=/usr/bin/python3
command -v "$py" >/dev/null || die "python3 is needed to read the scenario's phase times"

work="$(mktemp -d -t paonav-demo.XXXXXX)"
pids=()
cleanup() {
  local rc=$?
  trap - EXIT INT TERM
  local p
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$p" 2>/dev/null || true
    wait "$p" 2>/dev/null || true
  done
  if [ $keep -eq 1 ] || [ $rc -ne 0 ]; then
    printf 'paonav demo: logs and state kept in %s\n' "$work" >&2
  else
    rm -rf "$work"
  fi
  exit $rc
}
trap cleanup EXIT
trap 'printf "\npaonav demo: interrupted, stopping\n" >&2; exit 130' INT TERM

# Children die with the demo even if it is killed hard (PR_SET_PDEATHSIG).
spawn() {
  local log="$1"; shift
  if command -v setpriv >/dev/null; then
    setpriv --pdeathsig TERM -- "$@" >"$log" 2>&1 &
  else
    "$@" >"$log" 2>&1 &
  fi
  pids+=($!)
}

free_ports() {
  "$py" - "$1" <<'PY'
import socket, sys
socks = []
for _ in range(int(sys.argv[1])):
    s = socket.socket(); s.bind(("127.0.0.1", 0)); socks.append(s)
print(" ".join(str(s.getsockname()[1]) for s in socks))
PY
}
read -r p_frame p_tctl p_imu p_mctl p_nav p_cmd < <(free_ports 6)
p_web="${PAONAV_WEB_PORT:-8080}"
if ! "$py" -c "import socket,sys; s=socket.socket(); s.bind(('127.0.0.1', int(sys.argv[1])))" "$p_web" 2>/dev/null; then
  p_web_free=$(free_ports 1)
  printf 'paonav demo: port %s is taken, the page uses %s\n' "$p_web" "$p_web_free" >&2
  p_web=$p_web_free
fi

scen_args=()
sim="sim"
if [ -n "$scenario" ]; then scen_args=(--scenario "$scenario"); sim="sim:$scenario"; fi
"$scen_bin" "${scen_args[@]}" phases --json >"$work/phases.json" || die "cannot read the scenario"
"$scen_bin" "${scen_args[@]}" intrinsics --size "$size" --out "$work/camera.yaml" || die "cannot write the intrinsics"
json() { "$py" -c "import json,sys; d=json.load(open('$work/phases.json')); $1"; }
duration=$(json 'print(d["duration_s"])')
t0=$(json 'print(d["tracking_start_s"])')
cal_start=$(json 'print(min(p["start_s"] for p in d["phases"] if p["kind"].startswith("calibration")))')
cal_end=$(json 'print(max(p["end_s"] for p in d["phases"] if p["kind"].startswith("calibration")))')
reg_start=$(json 'print([p for p in d["phases"] if p["kind"]=="registration"][0]["start_s"])')
reg_end=$(json 'print([p for p in d["phases"] if p["kind"]=="registration"][0]["end_s"])')
"$scen_bin" "${scen_args[@]}" truth --at-s "$t0" --json >"$work/truth-t0.json"
read -r marker_dict marker_id marker_size < <(json 'm=d["marker"]; print(m["dictionary"], m["id"], m["size_m"])')
read -r side native_ri native_ra < <("$py" -c "
import json; d=json.load(open('$work/truth-t0.json'))
print(d['side'], d['radiographic']['inclination_deg'], d['radiographic']['anteversion_deg'])")

# CURVE on every link, as in a packaged install: one key pair per program and
# for this demo's CLI, the allow-lists, the host pinning both devices.
keys="$work/keys"
mkdir -p "$keys" && chmod go-w "$keys"  # key files in a group/world-writable directory are refused
for id in paonavd tracker marker demo-cli web; do
  "$cli_bin" keygen "$id" --dir "$keys" >/dev/null || die "paonav keygen $id failed"
done
"$cli_bin" allow "$keys/demo-cli.pub" --role command --allow-list "$keys/clients.toml" >/dev/null || die "paonav allow failed"
"$cli_bin" allow "$keys/paonavd.pub" --role host --allow-list "$keys/devices.toml" >/dev/null || die "paonav allow failed"
# The browser display commands (role command) and shows the camera (the tracker admits it as a host).
"$cli_bin" allow "$keys/web.pub" --role command --allow-list "$keys/clients.toml" >/dev/null || die "paonav allow failed"
"$cli_bin" allow "$keys/web.pub" --role host --allow-list "$keys/devices.toml" >/dev/null || die "paonav allow failed"

cat >"$work/paonavd.toml" <<EOF
# generated by tools/demo.sh
[tracker]
endpoint = "tcp://127.0.0.1:$p_frame"
control = "tcp://127.0.0.1:$p_tctl"
[marker]
endpoint = "tcp://127.0.0.1:$p_imu"
control = "tcp://127.0.0.1:$p_mctl"
[publish]
nav = "tcp://127.0.0.1:$p_nav"
command = "tcp://127.0.0.1:$p_cmd"
[security]
mode = "curve"
secret_key = "$keys/paonavd.key"
allow_list = "$keys/clients.toml"
tracker_key = "$keys/tracker.pub"
marker_key = "$keys/marker.pub"
[state]
dir = "$work/state"
[camera]
intrinsics = "$work/camera.yaml"
[marker_spec]
dictionary = "$marker_dict"
id = $marker_id
size_m = $marker_size
[fusion]
filter = "$fusion"
[calibration]
# The simulated hand gives ~12 poses, a few too close to each other to count.
pairs = 8
[plan]
side = "$side"
native_inclination_deg = $native_ri
native_anteversion_deg = $native_ra
EOF

epoch=$("$scen_bin" epoch --in-s 4)
cli=("$cli_bin" --host 127.0.0.1 --nav-port "$p_nav" --command-port "$p_cmd" --timeout-ms 3000
     --key "$keys/demo-cli.key" --server-key "$keys/paonavd.pub")
scenario_now() { "$py" -c "import time; print((time.monotonic_ns() - $epoch) / 1e9)"; }
wait_until() {  # scenario seconds
  local d
  d=$("$py" -c "import time; print(max(0.0, $1 - (time.monotonic_ns() - $epoch) / 1e9))")
  sleep "$d"
}
check_alive() {
  local p
  for p in "${pids[@]}"; do
    kill -0 "$p" 2>/dev/null || { tail -n 20 "$work"/*.log >&2; die "a program exited early (logs above)"; }
  done
}

say "scenario ${scenario:-built-in}: ${duration} s; calibration ${cal_start}-${cal_end} s, registration ${reg_start}-${reg_end} s, t0 ${t0} s"
say "starting paonav-tracker (sim camera $size $encoding), paonav-marker (sim BNO055), paonavd ($fusion) in $work"
spawn "$work/tracker.log" "$tracker_bin" --camera "$sim" --size "$size" --fps 30 --encoding "$encoding" \
  --publish "tcp://127.0.0.1:$p_frame" --control "tcp://127.0.0.1:$p_tctl" --sim-epoch "$epoch" --device-id tracker-01 \
  --secret-key "$keys/tracker.key" --allow-list "$keys/devices.toml"
spawn "$work/marker.log" "$marker_bin" --i2c "$sim" --gpio sim --publish "tcp://127.0.0.1:$p_imu" \
  --control "tcp://127.0.0.1:$p_mctl" --sim-epoch "$epoch" --device-id marker-07 \
  --secret-key "$keys/marker.key" --allow-list "$keys/devices.toml"
spawn "$work/paonavd.log" "$daemon_bin" --config "$work/paonavd.toml" --log-level info
spawn "$work/web.log" "$web_bin" --listen "127.0.0.1:$p_web" --nav "tcp://127.0.0.1:$p_nav" \
  --command "tcp://127.0.0.1:$p_cmd" --frames "tcp://127.0.0.1:$p_frame" \
  --secret-key "$keys/web.key" --paonavd-key "$keys/paonavd.pub" --tracker-key "$keys/tracker.pub"
sleep 1
check_alive
"${cli[@]}" status >/dev/null || die "paonavd does not answer (log: $work/paonavd.log)"
say "watch it in a browser: http://127.0.0.1:$p_web/  (live camera, angles, mode, workflow)"

wait_until 0
say "1/3 calibration: the hand-held marker is shown to the camera in $(json 'print(sum(1 for p in d["phases"] if p["kind"]=="calibration-hold"))') still poses"
wait_until "$cal_start"
max_s=$("$py" -c "print(max(1.0, $cal_end - (__import__('time').monotonic_ns() - $epoch) / 1e9))")
if ! "${cli[@]}" calibrate --max-s "$max_s" --min-pairs 6; then
  check_alive
  die "calibration failed (daemon log: $work/paonavd.log)"
fi

say "2/3 APP registration: the marker rests on the registration device"
wait_until "$("$py" -c "print($reg_start + min(3.0, ($reg_end - $reg_start) * 0.7))")"
"${cli[@]}" register --window-s 1.5 || die "registration failed (daemon log: $work/paonavd.log)"

say "3/3 tracking: marker on the fragment, t0"
wait_until "$t0"
"${cli[@]}" track || die "tracking did not start (daemon log: $work/paonavd.log)"

say "live angles beside the ground truth until the scenario ends ($("$py" -c "print(round($duration - ($t0), 1))") s)"
# The first live line is stamped: the time from `tools/dev demo` to an angle.
first_live=0
while IFS= read -r line; do
  printf '%s\n' "$line"
  if [ $first_live -eq 0 ] && [[ "$line" == *" live "* ]]; then
    first_live=1
    say "first live angle at $(date -u +%H:%M:%S) UTC, $(( $(date +%s) - ${PAONAV_DEMO_START:-$(date +%s)} + 0 )) s after tools/dev demo started"
  fi
done < <("${cli[@]}" watch --truth "$sim" --sim-epoch "$epoch" --until-scenario-end --rate-hz 10)
check_alive
"${cli[@]}" status || true
say "demo complete"
