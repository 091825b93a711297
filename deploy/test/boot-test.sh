#!/usr/bin/env bash
# Boot test of the installed units with systemd as PID 1 (install-test.sh
# runs it when systemd-nspawn is there, package systemd-container):
#   deploy/test/boot-test.sh ROOT WORKDIR
# ROOT is a bookworm root with the three paonav packages installed and the
# CURVE keys made (as install-test.sh leaves it before the purge); it is
# booted as it is, so pass a copy. The boards' hardware is not there, so a
# drop-in per unit adds the simulated devices to ExecStart (nothing else of
# the unit changes). Inside, one oneshot unit checks, with systemctl:
#   1. all three services reach active/running as Type=notify (READY=1 seen
#      by systemd), with their STATUS= text, as user paonav, and systemd made
#      the StateDirectory (/var/lib/paonav, paonav:paonav, 0750);
#   2. `paonav status` over CURVE gets both device links up from paonavd;
#   3. a hung program (SIGSTOP) is killed by the watchdog and restarted;
#   4. a program killed six times in a row is restarted every time: no start
#      limit strands it.
# The results come back in WORKDIR/boot-check.log; the exit code says
# whether every check passed. The container has its own network namespace
# (loopback only), so the default ports do not meet anything on this machine.
set -euo pipefail

root="${1:?usage: boot-test.sh ROOT WORKDIR}"
work="${2:?usage: boot-test.sh ROOT WORKDIR}"
say() { printf '\033[1m==> boot-test: %s\033[0m\n' "$*" >&2; }

# The simulated devices, by drop-in (the unit's ExecStart is cleared and set
# again with the sim arguments appended).
dropin() {
  local unit=$1; shift
  mkdir -p "$root/etc/systemd/system/$unit.d"
  printf '[Service]\nExecStart=\nExecStart=%s\n' "$*" >"$root/etc/systemd/system/$unit.d/boot-test.conf"
}
dropin paonav-tracker.service /usr/bin/paonav-tracker --config /etc/paonav/tracker.toml --camera sim --size 640x360 --fps 10
dropin paonav-marker.service /usr/bin/paonav-marker --config /etc/paonav/marker.toml --i2c sim --gpio sim
chroot "$root" paonav-scenario intrinsics --size 640x360 --out /etc/paonav/camera.yaml >/dev/null
chmod 0644 "$root/etc/paonav/camera.yaml"
# minbase has no /etc/hosts; the configs name localhost.
printf '127.0.0.1 localhost\n::1 localhost\n' >"$root/etc/hosts"
# A container needs no getty, and nothing should wait for a network.
for u in console-getty.service getty@.service systemd-networkd-wait-online.service; do
  ln -sf /dev/null "$root/etc/systemd/system/$u"
done

cat >"$root/usr/local/sbin/paonav-boot-check" <<'SH'
#!/bin/bash
# Runs inside the booted root; every line of output is a result.
set -u
fails=0
ok() { echo "ok   $*"; }
bad() { echo "FAIL $*"; fails=$((fails + 1)); }
prop() { systemctl show -p "$2" --value "$1"; }
wait_active() {  # unit seconds
  local i
  for i in $(seq $(( $2 * 5 ))); do
    [ "$(prop "$1" ActiveState)/$(prop "$1" SubState)" = active/running ] && return 0
    sleep 0.2
  done
  return 1
}
units="paonavd.service paonav-tracker.service paonav-marker.service"
for u in $units; do
  if wait_active "$u" 60; then
    ok "$u active/running as $(prop "$u" User), Type=$(prop "$u" Type), status: $(prop "$u" StatusText)"
  else
    bad "$u is $(prop "$u" ActiveState)/$(prop "$u" SubState) ($(prop "$u" Result))"
    journalctl -u "$u" --no-pager -n 20 | sed 's/^/     /'
  fi
done
st=$(stat -c '%U:%G %a' /var/lib/paonav 2>/dev/null || echo missing)
[ "$st" = "paonav:paonav 750" ] && ok "StateDirectory /var/lib/paonav $st" || bad "StateDirectory /var/lib/paonav is $st"
up=0
for i in $(seq 30); do
  if paonav --key /root/boot-test.key --server-key /etc/paonav/keys/paonavd.pub --host 127.0.0.1 --timeout-ms 2000 \
       status >/tmp/status.txt 2>&1 && grep -q "tracker up" /tmp/status.txt && grep -q "marker up" /tmp/status.txt; then
    up=1; break
  fi
  sleep 0.5
done
[ $up -eq 1 ] && ok "paonav status: $(grep -E 'tracker up|marker up' /tmp/status.txt | tr '\n' ' ')" \
  || { bad "paonav status without both links up"; sed 's/^/     /' /tmp/status.txt; }

# 3. The watchdog: a stopped process sends no WATCHDOG=1.
u=paonav-marker.service
before=$(prop $u NRestarts); pid=$(prop $u MainPID)
kill -STOP "$pid"
restarted=0
for i in $(seq 100); do
  [ "$(prop $u NRestarts)" -gt "$before" ] && [ "$(prop $u MainPID)" != "$pid" ] && wait_active $u 10 && { restarted=1; break; }
  sleep 0.2
done
if [ $restarted -eq 1 ] && journalctl -u $u --no-pager | grep -qi 'watchdog timeout'; then
  ok "$u stopped (SIGSTOP): killed by the watchdog and restarted (NRestarts $before -> $(prop $u NRestarts))"
else
  bad "$u stopped (SIGSTOP): not restarted by the watchdog (NRestarts $(prop $u NRestarts), $(prop $u ActiveState))"
  journalctl -u $u --no-pager -n 10 | sed 's/^/     /'
fi

# 4. No start limit: six crashes in a row, each restarted.
u=paonav-tracker.service
before=$(prop $u NRestarts)
for n in 1 2 3 4 5 6; do
  kill -KILL "$(prop $u MainPID)" 2>/dev/null
  sleep 0.3
  wait_active $u 15 || break
done
after=$(prop $u NRestarts)
if wait_active $u 15 && [ "$after" -ge $((before + 6)) ]; then
  ok "$u killed 6 times: restarted every time (NRestarts $before -> $after), still active"
else
  bad "$u killed 6 times: $(prop $u ActiveState)/$(prop $u Result), NRestarts $before -> $after"
fi
echo "done fails=$fails"
SH
chmod 0755 "$root/usr/local/sbin/paonav-boot-check"
cat >"$root/etc/systemd/system/paonav-boot-check.service" <<'UNIT'
[Unit]
Description=paonav boot test (deploy/test/boot-test.sh)
After=paonavd.service paonav-tracker.service paonav-marker.service

[Service]
Type=oneshot
ExecStart=/bin/sh -c '/usr/local/sbin/paonav-boot-check >/root/boot-check.log 2>&1'
ExecStopPost=/bin/systemctl poweroff --no-block
UNIT
ln -sf /etc/systemd/system/paonav-boot-check.service "$root/etc/systemd/system/multi-user.target.wants/paonav-boot-check.service"
chroot "$root" paonav keygen boot-test --dir /root --role command --allow-list /etc/paonav/keys/clients.toml >/dev/null

say "booting the root with systemd-nspawn (systemd as PID 1)"
rc=0
timeout 300 systemd-nspawn --quiet --register=no --private-network --keep-unit -D "$root" -b \
  >"$work/boot-console.log" 2>&1 </dev/null || rc=$?
if [ ! -f "$root/root/boot-check.log" ]; then
  tail -30 "$work/boot-console.log" >&2
  echo "boot-test: the root did not boot to the check (systemd-nspawn exit $rc; console in $work/boot-console.log)" >&2
  exit 1
fi
cp "$root/root/boot-check.log" "$work/boot-check.log"
sed 's/^/    /' "$work/boot-check.log" >&2
grep -q '^done fails=0$' "$work/boot-check.log"
