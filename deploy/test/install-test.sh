#!/usr/bin/env bash
# Install test of the amd64 packages in a minimal Debian bookworm root
# (tools/dev install-test; CI runs it after tools/dev package).
#   deploy/test/install-test.sh CACHE_DIR DEB...
#   deploy/test/install-test.sh CACHE_DIR      (only make the cached root)
# Needs root (debootstrap, chroot, mounts). What it checks, in a fresh copy of
# a cached debootstrap root:
#   1. apt installs the packages from a local file repository, with their
#      Depends resolved from Debian's archive (downloaded debs are cached);
#   2. the paonav user and its groups exist (sysusers.d), units are enabled
#      (deb-systemd-helper) and not running, conffiles are registered;
#   3. systemd-analyze verify passes for every installed unit;
#   4. paonavd, paonav-tracker and paonav-marker start as user paonav from
#      their installed configs (/etc/paonav/*.toml; the test adds only
#      loopback ports, the simulated devices and intrinsics on the command
#      line), each sends READY=1 and WATCHDOG=1 to a notify socket as systemd
#      would see it, and `paonav status` gets an answer from the installed
#      paonavd naming both devices;
#   4b. with systemd-nspawn (systemd-container), a copy of that root booted
#      with systemd as PID 1 (boot-test.sh): the units started by systemd,
#      StateDirectory, the watchdog's kill and restarts without a start limit;
#   5. purge leaves no paonav file behind except /var/lib/paonav (the units'
#      StateDirectory) and the paonav user.
# Not exercised: the sandbox's effect on real devices (DevicePolicy with a
# camera or an I2C bus present) and LimitRTPRIO's real-time priority.
set -euo pipefail

cache="${1:-}"; shift || true
[ -n "$cache" ] || { echo "usage: $0 CACHE_DIR [DEB...]" >&2; exit 2; }
[ "$(id -u)" -eq 0 ] || { echo "install-test: needs root (chroot, mounts)" >&2; exit 2; }
debs=()
for d in "$@"; do debs+=("$(readlink -f "$d")"); done

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
say() { printf '\033[1m==> install-test: %s\033[0m\n' "$*" >&2; }
fail() { printf 'install-test: FAIL: %s\n' "$*" >&2; exit 1; }

suite=bookworm
mirror="${PAONAV_DEBIAN_MIRROR:-http://deb.debian.org/debian}"
include="systemd,init-system-helpers,ca-certificates"
# The cached root is keyed by everything that shapes it.
key=$(printf '%s|%s|%s|minbase|v1' "$suite" "$mirror" "$include" | sha256sum | cut -c1-16)
base="$cache/root-$suite-$key"
archives="$cache/apt-archives"
mkdir -p "$cache" "$archives/partial"

if [ ! -f "$base/.complete" ]; then
  say "debootstrap --variant=minbase $suite (once; cached in $base)"
  rm -rf "$base.partial"
  debootstrap --variant=minbase --include="$include" "$suite" "$base.partial" "$mirror" \
    >"$cache/debootstrap.log" 2>&1 || { tail -20 "$cache/debootstrap.log" >&2; fail "debootstrap failed (log $cache/debootstrap.log)"; }
  chroot "$base.partial" apt-get clean
  rm -rf "$base"
  mv "$base.partial" "$base"
  touch "$base/.complete"
fi
[ ${#debs[@]} -gt 0 ] || exit 0

work=$(mktemp -d /tmp/paonav-install-test.XXXXXX)
root="$work/root"
mounts=()
pids=()
cleanup() {
  local rc=$? p m
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  for ((i=${#mounts[@]}-1; i>=0; i--)); do umount -l "${mounts[$i]}" 2>/dev/null || true; done
  if [ $rc -eq 0 ]; then rm -rf "$work"; else echo "install-test: kept $work" >&2; fi
  exit $rc
}
trap cleanup EXIT
bind() { mkdir -p "$2"; mount --bind "$1" "$2"; mounts+=("$2"); }

say "fresh root from the cache"
cp -a --reflink=auto "$base" "$root"
rm -f "$root/.complete"
mount -t proc proc "$root/proc"; mounts+=("$root/proc")
bind /dev "$root/dev"
bind "$archives" "$root/var/cache/apt/archives"
cp /etc/resolv.conf "$root/etc/resolv.conf"
in_root() { chroot "$root" env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin LANG=C.UTF-8 DEBIAN_FRONTEND=noninteractive "$@"; }

# A local file repository: apt resolves the packages' Depends like any other.
mkdir -p "$root/srv/paonav"
cp "${debs[@]}" "$root/srv/paonav/"
( cd "$root/srv/paonav" && dpkg-scanpackages --multiversion . /dev/null >Packages 2>/dev/null )
echo "deb [trusted=yes] file:/srv/paonav ./" >"$root/etc/apt/sources.list.d/paonav.list"
# Nothing may start during installation (there is no systemd anyway).
printf '#!/bin/sh\nexit 101\n' >"$root/usr/sbin/policy-rc.d"; chmod 0755 "$root/usr/sbin/policy-rc.d"

names=()
for d in "${debs[@]}"; do names+=("$(dpkg-deb -f "$d" Package)"); done
find "$root" -xdev -path "$root/proc" -prune -o -print | sed "s|^$root||" | sort >"$work/before.txt"

say "apt-get install ${names[*]}"
in_root apt-get update -qq >"$work/apt.log" 2>&1 || { cat "$work/apt.log" >&2; fail "apt-get update"; }
in_root apt-get install -y -q --no-install-recommends "${names[@]}" >>"$work/apt.log" 2>&1 \
  || { tail -40 "$work/apt.log" >&2; fail "apt-get install"; }

say "user, groups, enablement, conffiles"
in_root getent passwd paonav >/dev/null || fail "no paonav user after install (sysusers.d)"
groups=$(in_root id -nG paonav)
for n in "${names[@]}"; do
  case "$n" in
    paonav-host) unit=paonavd.service ;;
    paonav-tracker) unit=paonav-tracker.service; [[ " $groups " == *" video "* ]] || fail "paonav not in group video: $groups" ;;
    paonav-marker) unit=paonav-marker.service
      for g in i2c gpio; do [[ " $groups " == *" $g "* ]] || fail "paonav not in group $g: $groups"; done
      [ -f "$root/usr/lib/modules-load.d/paonav-marker.conf" ] || fail "no modules-load.d entry for i2c-dev" ;;
  esac
  [ -L "$root/etc/systemd/system/multi-user.target.wants/$unit" ] || fail "$unit is not enabled by $n's postinst"
  in_root dpkg-query -W -f='${Conffiles}\n' "$n" | grep -q '/etc/paonav/' || fail "$n has no conffile in /etc/paonav"
  say "systemd-analyze verify $unit"
  in_root systemd-analyze verify "/usr/lib/systemd/system/$unit" >"$work/verify-$unit.log" 2>&1 \
    || { cat "$work/verify-$unit.log" >&2; fail "systemd-analyze verify $unit"; }
  if [ -s "$work/verify-$unit.log" ]; then cat "$work/verify-$unit.log" >&2; fail "systemd-analyze verify $unit printed warnings"; fi
done

have() { [[ " ${names[*]} " == *" $1 "* ]]; }
ran=0
if have paonav-host && have paonav-tracker && have paonav-marker; then
  say "start the installed programs as user paonav from their installed configs"
  read -r p_frame p_tctl p_imu p_mctl p_nav p_cmd < <(python3 - <<'PY'
import socket
s = [socket.socket() for _ in range(6)]
for x in s: x.bind(("127.0.0.1", 0))
print(" ".join(str(x.getsockname()[1]) for x in s))
PY
)
  # What systemd would do before ExecStart: create the StateDirectory.
  in_root install -d -o paonav -g paonav -m 0750 /var/lib/paonav
  in_root paonav-scenario intrinsics --size 640x360 --out /etc/paonav/camera.yaml >/dev/null
  chmod 0644 "$root/etc/paonav/camera.yaml"
  epoch=$(in_root paonav-scenario epoch --in-s 3)
  # One notify socket per program, as systemd passes NOTIFY_SOCKET.
  notify_listen() {
    python3 - "$root/run/$1.sock" "$work/$1.notify" <<'PY' &
import os, socket, sys
path, out = sys.argv[1], sys.argv[2]
s = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM); s.bind(path); os.chmod(path, 0o666)
s.settimeout(60)
seen = set()
with open(out, "w") as f:
    while not {"READY=1", "WATCHDOG=1"} <= seen:
        try: msg = s.recv(4096).decode()
        except socket.timeout: break
        for line in msg.split("\n"):
            f.write(line + "\n"); f.flush(); seen.add(line)
PY
    pids+=($!)
  }
  # The installed configs are CURVE with keys under /etc/paonav/keys, as
  # deploy/provision writes them (deploy/SECURITY.md): make them here.
  keys=/etc/paonav/keys
  in_root mkdir -p "$keys"
  in_root paonav keygen paonavd --dir "$keys" --role host --allow-list "$keys/devices.toml" >/dev/null \
    && in_root paonav keygen tracker --dir "$keys" >/dev/null \
    && in_root paonav keygen marker --dir "$keys" >/dev/null \
    && in_root paonav keygen install-test --dir /root --role command --allow-list "$keys/clients.toml" >/dev/null \
    || fail "paonav keygen"
  in_root chown paonav:paonav "$keys/paonavd.key" "$keys/tracker.key" "$keys/marker.key"
  for p in paonavd tracker marker; do notify_listen $p; done
  for _ in $(seq 50); do [ -S "$root/run/paonavd.sock" ] && [ -S "$root/run/tracker.sock" ] && [ -S "$root/run/marker.sock" ] && break; sleep 0.1; done
  as_paonav() {
    local sock=$1; shift
    # exec: the background job's PID is the program's, so the TERM below reaches it.
    exec chroot --userspec=paonav:paonav "$root" env -i PATH=/usr/sbin:/usr/bin HOME=/var/lib/paonav \
      NOTIFY_SOCKET="/run/$sock.sock" WATCHDOG_USEC=2000000 "$@"
  }
  as_paonav tracker paonav-tracker --config /etc/paonav/tracker.toml --camera sim --sim-epoch "$epoch" --size 640x360 --fps 10 \
    --publish "tcp://127.0.0.1:$p_frame" --control "tcp://127.0.0.1:$p_tctl" >"$work/tracker.log" 2>&1 &
  pids+=($!)
  as_paonav marker paonav-marker --config /etc/paonav/marker.toml --i2c sim --gpio sim --sim-epoch "$epoch" \
    --publish "tcp://127.0.0.1:$p_imu" --control "tcp://127.0.0.1:$p_mctl" >"$work/marker.log" 2>&1 &
  pids+=($!)
  as_paonav paonavd paonavd --config /etc/paonav/paonavd.toml --state-dir /var/lib/paonav \
    --tracker "tcp://127.0.0.1:$p_frame" --tracker-control "tcp://127.0.0.1:$p_tctl" \
    --marker "tcp://127.0.0.1:$p_imu" --marker-control "tcp://127.0.0.1:$p_mctl" \
    --nav "tcp://127.0.0.1:$p_nav" --command "tcp://127.0.0.1:$p_cmd" >"$work/paonavd.log" 2>&1 &
  pids+=($!)

  for p in paonavd tracker marker; do
    for _ in $(seq 200); do
      grep -qx WATCHDOG=1 "$work/$p.notify" 2>/dev/null && grep -qx READY=1 "$work/$p.notify" && break
      sleep 0.1
    done
    grep -qx READY=1 "$work/$p.notify" 2>/dev/null || { tail -20 "$work"/*.log >&2; fail "$p sent no READY=1"; }
    grep -qx WATCHDOG=1 "$work/$p.notify" || { tail -20 "$work"/*.log >&2; fail "$p sent no WATCHDOG=1"; }
    say "$p: $(grep -m1 '^STATUS=' "$work/$p.notify" || true)"
  done
  ok=0
  for _ in $(seq 20); do
    # minbase has no /etc/hosts: the address, not "localhost".
    if in_root paonav --key /root/install-test.key --server-key "$keys/paonavd.pub" --host 127.0.0.1 \
         --command-port "$p_cmd" --nav-port "$p_nav" --timeout-ms 2000 status >"$work/status.txt" 2>&1 \
       && grep -q "tracker up" "$work/status.txt" && grep -q "marker up" "$work/status.txt"; then ok=1; break; fi
    sleep 0.2
  done
  cat "$work/status.txt" >&2
  [ $ok -eq 1 ] || { tail -20 "$work"/*.log >&2; fail "paonav status got no answer from the installed paonavd with both links up"; }
  grep -Eq "tracker up[^,]*\(CURVE" "$work/status.txt" && grep -Eq "marker up[^,]*\(CURVE" "$work/status.txt" \
    || fail "the installed system's device links are not CURVE-encrypted"
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  pids=()
  ran=1
  rm -f "$root"/run/*.sock "$root/etc/paonav/camera.yaml"
  # The same installation booted with systemd as PID 1: what a chroot cannot
  # show (Type=notify seen by systemd, StateDirectory, the watchdog's kill,
  # restarts without a start limit). In a copy, so the purge below is judged
  # on the chroot's installation alone.
  if command -v systemd-nspawn >/dev/null; then
    say "boot the installed root with systemd as PID 1 (systemd-nspawn)"
    umount -l "$root/var/cache/apt/archives" "$root/dev" "$root/proc" 2>/dev/null || true
    mounts=()
    cp -a --reflink=auto "$root" "$work/boot-root"
    "$here/boot-test.sh" "$work/boot-root" "$work" || fail "the booted installation failed its checks (above)"
    rm -rf "$work/boot-root"
    mount -t proc proc "$root/proc"; mounts+=("$root/proc")
    bind /dev "$root/dev"
    bind "$archives" "$root/var/cache/apt/archives"
  else
    say "systemd-nspawn not found (package systemd-container): the units are not booted"
  fi
fi

# The keys are the administrator's (made by paonav keygen, not shipped): they
# go with the administrator, before the purge is judged.
rm -rf "$root/etc/paonav/keys" "$root/root/install-test.key" "$root/root/install-test.pub"
say "apt-get purge ${names[*]}"
in_root apt-get purge -y -q "${names[@]}" >>"$work/apt.log" 2>&1 || { tail -20 "$work/apt.log" >&2; fail "apt-get purge"; }
# Every path that names paonav and was not there before, except the state.
find "$root" -xdev -path "$root/proc" -prune -o -print | sed "s|^$root||" | sort >"$work/after.txt"
comm -13 "$work/before.txt" "$work/after.txt" | grep -i paonav | grep -v '^/var/lib/paonav\(/\|$\)' \
  | grep -v '^/srv/paonav\(/\|$\)' | grep -v '^/var/lib/apt/lists/' | grep -v '^/etc/apt/sources.list.d/paonav.list$' \
  >"$work/left.txt" || true
if [ -s "$work/left.txt" ]; then cat "$work/left.txt" >&2; fail "purge left these behind"; fi
for f in /etc/paonav /usr/lib/systemd/system/paonavd.service /etc/systemd/system/multi-user.target.wants/paonavd.service; do
  [ ! -e "$root$f" ] || fail "$f still exists after purge"
done
if [ $ran -eq 1 ]; then
  [ -n "$(ls -A "$root/var/lib/paonav")" ] || fail "the state paonavd wrote did not survive the purge"
  in_root getent passwd paonav >/dev/null || fail "the paonav user (owner of the kept state) was removed"
fi
say "passed: ${names[*]}"
