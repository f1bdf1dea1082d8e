#!/usr/bin/env bash
# A full disk and a read-only folder: one clear sentence, exit 1, nothing
# left behind; the same for the --stats JSON, where the mesh written
# elsewhere is taken back and a stats file that was there stays as it was.
# Uses small tmpfs mounts (the tests run as root).
set -u
bin=${COG_BIN:?COG_BIN must point at the build folder}
dir=${COG_SCRATCH:-$(mktemp -d)}
rm -rf "$dir" && mkdir -p "$dir/full" "$dir/ro"
fails=0
passes=0
ok() { passes=$((passes + 1)); }
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }
cleanup() { umount "$dir/full" 2>/dev/null; umount "$dir/ro" 2>/dev/null; }
trap cleanup EXIT

"$bin/cogmesh-synth" sphere --size 40 -o "$dir/sphere.tif" >/dev/null || bad "synth"
mount -t tmpfs -o size=64k tmpfs "$dir/full" || { bad "cannot mount a small tmpfs (the tests need root)"; }
mount -t tmpfs -o ro,size=64k tmpfs "$dir/ro" || { bad "cannot mount a read-only tmpfs (the tests need root)"; }
for fmt in vtu msh inp stl; do
  err=$("$bin/cogmesh" "$dir/sphere.tif" -o "$dir/full/s.$fmt" -q 2>&1)
  rc=$?
  [ "$rc" = 1 ] && ok || bad "full disk ($fmt): exit $rc"
  case "$err" in "cogmesh: "*"No space left on device"*) ok ;; *) bad "full disk ($fmt): '$err'" ;; esac
  [ -z "$(ls -A "$dir/full")" ] && ok || bad "full disk ($fmt) left $(ls -A "$dir/full")"
  err=$("$bin/cogmesh" "$dir/sphere.tif" -o "$dir/ro/s.$fmt" -q 2>&1)
  rc=$?
  [ "$rc" = 1 ] && ok || bad "read-only folder ($fmt): exit $rc"
  case "$err" in "cogmesh: "*"Read-only file system"*) ok ;; *) bad "read-only folder ($fmt): '$err'" ;; esac
  [ "$(printf '%s\n' "$err" | wc -l)" = 1 ] && ok || bad "read-only folder ($fmt): more than one line"
done
# --stats on the full disk over an old stats file; the mesh on a disk with room.
printf 'old stats\n' > "$dir/full/s.json"
dd if=/dev/zero of="$dir/full/filler" bs=4096 2>/dev/null
for q in "" -q; do
  err=$("$bin/cogmesh" "$dir/sphere.tif" -o "$dir/s.vtu" --stats "$dir/full/s.json" $q 2>&1 >/dev/null)
  rc=$?
  [ "$rc" = 1 ] && ok || bad "stats on a full disk ($q): exit $rc"
  case "$err" in "cogmesh: "*"$dir/full/s.json"*"No space left on device") ok ;; *) bad "stats on a full disk ($q): '$err'" ;; esac
  [ "$(printf '%s\n' "$err" | wc -l)" = 1 ] && ok || bad "stats on a full disk ($q): more than one line"
  [ "$(cat "$dir/full/s.json")" = "old stats" ] && ok || bad "stats on a full disk ($q): the old stats file changed"
  [ "$(ls -A "$dir/full" | tr '\n' ' ')" = "filler s.json " ] && ok || bad "stats on a full disk ($q) left $(ls -A "$dir/full")"
  [ ! -e "$dir/s.vtu" ] && ok || bad "stats on a full disk ($q): the mesh was kept without its stats"
  err=$("$bin/cogmesh" "$dir/sphere.tif" -o "$dir/s.vtu" --stats "$dir/ro/s.json" $q 2>&1 >/dev/null)
  rc=$?
  [ "$rc" = 1 ] && ok || bad "stats in a read-only folder ($q): exit $rc"
  case "$err" in "cogmesh: "*"$dir/ro/s.json"*"Read-only file system") ok ;; *) bad "stats in a read-only folder ($q): '$err'" ;; esac
  [ ! -e "$dir/s.vtu" ] && ok || bad "stats in a read-only folder ($q): the mesh was kept without its stats"
done
rm -f "$dir/full/filler"

echo "$passes passed, $fails failed"
[ "$fails" = 0 ]
