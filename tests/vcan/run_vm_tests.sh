#!/usr/bin/env bash
# Runs the vcan suite (tests/vcan/vcan_suite.sh) on a real Linux CAN stack.
# - Host with a vcan0 interface: runs the suite directly.
# - Host without CAN (socket(AF_CAN) fails): boots Debian's stock kernel
#   under QEMU TCG with a busybox initramfs holding the CAN modules (can,
#   can-raw, can-dev, vcan), our programs, can-utils and tc, each with the
#   libraries ldd lists (so ASan builds work too), and runs the suite there.
#   The guest has no network (-nic none); vcan0 lives inside it.
# Files the suite writes to /out are printed on the console between markers
# and land in WORK/out; host-side checks (dsarl decode and python3-can on
# the captured log) run on them here. Prints one summary line and exits with the suite's code.
#
# usage: run_vm_tests.sh BIN_DIR SOURCE_DIR
#   BIN_DIR holds host_tools/{dsarl,dsarl-firmware,dsarl-plant} and
#   tests/dsarl_vcan_tests of one build.
# env: DSARL_VCAN_CACHE  kernel package cache (default SOURCE_DIR/build/vcan-cache)
#      DSARL_VCAN_WORK   initramfs and console log (default BIN_DIR/vcan-vm)
#      DSARL_VCAN_TIMEOUT seconds for the whole VM run (default 2700)
#      DSARL_VCAN_MODE   auto (default), direct or vm
#      DSARL_VCAN_CASES  cases of the lockstep comparison (default 50)
#      DSARL_VCAN_IN_MEMORY=1  also run dsarl-firmware with its kernel quantized at start-up (slow under TCG)
set -euo pipefail

# All in a function, so bash has read the whole script before it runs any of
# it (an edit during a run cannot shift what it executes).
main() {
bin_dir=$(cd "$1" && pwd)
src_dir=$(cd "$2" && pwd)
cache=${DSARL_VCAN_CACHE:-$src_dir/build/vcan-cache}
work=${DSARL_VCAN_WORK:-$bin_dir/vcan-vm}
vm_timeout=${DSARL_VCAN_TIMEOUT:-2700}
mode=${DSARL_VCAN_MODE:-auto}
started=$(date +%s)

programs=("$bin_dir/host_tools/dsarl-firmware" "$bin_dir/host_tools/dsarl-plant" "$bin_dir/tests/dsarl_vcan_firmware"
  "$bin_dir/tests/dsarl_vcan_plant" "$bin_dir/tests/dsarl_vcan_tests")
for p in "${programs[@]}"; do
  [[ -x $p ]] || { echo "vcan: $p is missing (build it first)" >&2; exit 1; }
done
weights=$src_dir/weights/dsarl_invisible.json

rm -rf "$work/out" "$work/ref"
mkdir -p "$work/out" "$work/ref"

# The in-process runs the suite's lockstep test compares with, computed
# natively here by the same plant program (both at once: two cores).
cases=${DSARL_VCAN_CASES:-50}
half=$((cases / 2))
reference() {  # NODE FIRST COUNT
  "$bin_dir/tests/dsarl_vcan_plant" --policy "$weights" --kernel generated --first "$2" --cases "$3" \
    --reference-out "$work/ref/lockstep_node$1.json" >"$work/ref/lockstep_node$1.txt" 2>&1
}
reference 2 0 $half & r2=$!
reference 3 $half $((cases - half)) & r3=$!
wait $r2 && reference 9 0 3 >/dev/null; r9=$?  # the flood test's (vcan_suite.sh 7b)
if ! wait $r3 || [[ $r9 -ne 0 ]]; then
  echo "vcan: the host-side in-process runs failed:" >&2; cat "$work/ref/"*.txt >&2; exit 1
fi
echo "vcan: in-process runs of $cases cases computed on the host ($(($(date +%s) - started)) s)"

host_checks() {  # on the files the suite exported
  local log=$work/out/session.log decoded=$work/out/session.decoded
  if [[ ! -s $log ]]; then
    echo "--- FAIL host: the suite exported no candump capture"; return 1
  fi
  # Every message row of the summary (message, frames, bad) must have 0 bad;
  # the capture must hold commands and a committed snapshot.
  if "$bin_dir/host_tools/dsarl" decode "$log" --node 5 >"$decoded" 2>&1 &&
    awk '/^summary:/{s=1; next} s && NF==3 && $2 ~ /^[0-9]+$/ {if ($3 != 0) bad=1; n[$1]=$2}
         END {exit (bad || n["VelocityCommand"] == 0 || n["SnapshotCommit"] == 0)}' "$decoded" &&
    grep -q "crc ok" "$decoded"; then
    echo "--- PASS host: dsarl decode parses the candump -L capture ($(wc -l <"$log") frames, none bad)"
  else
    echo "--- FAIL host: dsarl decode of the candump -L capture (see $decoded)"; return 1
  fi
  # python3-can (Debian's, so /usr/bin/python3) reads the same capture: every
  # frame as its text says, and as many node-5 commands as dsarl decode found.
  local commands py
  commands=$(awk '$1 == "VelocityCommand" && NF == 3 {print $2}' "$decoded")
  if py=$(/usr/bin/python3 "$src_dir/tests/vcan/python_can_reads_capture.py" "$log" 5 2>&1) &&
    [[ $py == *", $commands velocity commands of node 5" ]]; then
    echo "--- PASS host: $py, as dsarl decode"
  else
    echo "--- FAIL host: python3-can on the candump -L capture: $py (dsarl decode: $commands commands)"; return 1
  fi
}

if [[ $mode == direct || ( $mode == auto && -e /sys/class/net/vcan0 ) ]]; then
  echo "vcan: host has vcan0: running the suite directly"
  set +e
  DSARL_VCAN_CASES=$cases BIN="$bin_dir" WEIGHTS="$weights" OUT="$work/out" REF_DIR="$work/ref" IFACE=vcan0 bash "$src_dir/tests/vcan/vcan_suite.sh" | tee "$work/console.log"
  rc=${PIPESTATUS[0]}
  host_checks; hrc=$?
  set -e
  ((rc == 0 && hrc == 0)) && result=0 || result=1
  echo "vcan summary: mode direct, suite rc=$rc, host checks rc=$hrc, $(($(date +%s) - started)) s"
  exit $result
fi

# ---- the kernel: Debian's stock package, resolved at run time, cached
command -v qemu-system-x86_64 >/dev/null || { echo "vcan: qemu-system-x86_64 missing (apt-get install qemu-system-x86)" >&2; exit 1; }
[[ -x /bin/busybox ]] || { echo "vcan: /bin/busybox missing (apt-get install busybox-static)" >&2; exit 1; }
[[ -x /usr/sbin/tc ]] || { echo "vcan: /usr/sbin/tc missing (apt-get install iproute2)" >&2; exit 1; }
mkdir -p "$cache"
pkg=$(apt-cache depends linux-image-amd64 | awk '/Depends: linux-image-[0-9]/{print $2; exit}')
[[ -n $pkg ]] || { echo "vcan: apt-cache cannot resolve linux-image-amd64" >&2; exit 1; }
kv=${pkg#linux-image-}
kroot=$cache/kroot-$kv
if [[ ! -e $kroot/boot/vmlinuz-$kv ]]; then
  if ! ls "$cache/${pkg}"_*.deb >/dev/null 2>&1; then
    (cd "$cache" && apt-get download "$pkg" 2>&1 | tail -1)
  fi
  rm -rf "$kroot.tmp" && dpkg-deb -x "$(ls "$cache/${pkg}"_*.deb | head -1)" "$kroot.tmp" && mv "$kroot.tmp" "$kroot"
fi
kmods=$kroot/lib/modules/$kv/kernel

# ---- the initramfs
root=$work/initrd
rm -rf "$root"
mkdir -p "$root"/{bin,mods,proc,sys,dev,tmp,out,weights,suite,ref}
cp /bin/busybox "$root/bin/"
cp "$kmods/drivers/net/can/dev/can-dev.ko" "$kmods/drivers/net/can/vcan.ko" "$kmods/net/can/can.ko" "$kmods/net/can/can-raw.ko" "$root/mods/"
copy_with_libs() {
  cp "$1" "$root/bin/"
  local lib
  for lib in $(ldd "$1" | grep -o '/[^ ]*'); do
    [[ -e $root$lib ]] && continue
    mkdir -p "$root$(dirname "$lib")"
    cp -L "$lib" "$root$lib"
  done
}
for p in "${programs[@]}" /usr/bin/candump /usr/bin/cansend /usr/bin/cangen /usr/bin/canplayer /usr/sbin/tc; do copy_with_libs "$p"; done
# iproute2's tc where the test looks for it (busybox's shell prefers its own tc applet).
mkdir -p "$root/usr/sbin" && mv "$root/bin/tc" "$root/usr/sbin/tc"
cp "$weights" "$root/weights/"
cp "$work/ref/"*.json "$root/ref/"
cp "$src_dir/tests/vcan/vcan_suite.sh" "$root/suite/"
cat >"$root/init" <<'INIT'
#!/bin/busybox sh
/bin/busybox --install -s /bin
export PATH=/bin
mount -t proc proc /proc; mount -t sysfs sys /sys; mount -t devtmpfs dev /dev; mount -t tmpfs tmp /tmp
for m in can-dev vcan can can-raw; do insmod /mods/$m.ko || echo "insmod $m failed"; done
ip link add dev vcan0 type vcan && ip link set up vcan0
ip link set lo up
echo "=== guest up: $(uname -r), $(nproc) cpu"
DSARL_VCAN_CASES=__CASES__ DSARL_VCAN_IN_MEMORY=__IN_MEMORY__ BIN=/bin WEIGHTS=/weights/dsarl_invisible.json OUT=/out REF_DIR=/ref IFACE=vcan0 sh /suite/vcan_suite.sh
echo "=== rc=$?"
for f in /out/*; do
  [ -f "$f" ] || continue
  echo "=== file $(basename "$f") begin"; cat "$f"; echo "=== file end"
done
echo "=== guest done"
poweroff -f
INIT
sed -i "s/__CASES__/$cases/; s/__IN_MEMORY__/${DSARL_VCAN_IN_MEMORY:-}/" "$root/init"
chmod +x "$root/init"
(cd "$root" && find . | cpio -o -H newc 2>/dev/null | gzip -1 >"$work/initrd.gz")

# ---- boot (TCG; -cpu max so AVX2 builds run; no network; a panic ends QEMU)
echo "vcan: booting $pkg under QEMU TCG ($(du -h "$work/initrd.gz" | cut -f1) initramfs)"
set +e
timeout "$vm_timeout" qemu-system-x86_64 -machine q35 -accel tcg -cpu max -m 1024 -smp 2 -nographic -no-reboot -nic none \
  -kernel "$kroot/boot/vmlinuz-$kv" -initrd "$work/initrd.gz" -append "console=ttyS0 quiet panic=-1" </dev/null |
  sed -u 's/\r$//' >"$work/console.log"
qrc=${PIPESTATUS[0]}
set -e
# The console without the exported files, then the files into WORK/out.
awk '/^=== file .* begin$/{skip=1} !skip{print} /^=== file end$/{skip=0}' "$work/console.log"
awk -v out="$work/out" '/^=== file end$/{f=""; next} f!=""{print > f; next} /^=== file .* begin$/{f=out "/" $3}' "$work/console.log"
rc=$(sed -n 's/^=== rc=\([0-9]*\)$/\1/p' "$work/console.log" | tail -1)
set +e
host_checks; hrc=$?
set -e
elapsed=$(($(date +%s) - started))
if [[ -z $rc ]]; then
  echo "vcan summary: FAIL, the guest gave no result (qemu rc=$qrc; timeout ${vm_timeout}s?), ${elapsed} s; console: $work/console.log"
  exit 1
fi
((rc == 0 && hrc == 0)) && result=0 || result=1
echo "vcan summary: $( ((result == 0)) && echo PASS || echo FAIL ), kernel $kv under QEMU TCG, suite rc=$rc, host checks rc=$hrc, ${elapsed} s"
exit $result
}
main "$@"
