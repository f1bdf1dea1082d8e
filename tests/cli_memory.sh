#!/usr/bin/env bash
# Memory limits through the executable: a run under --max-memory that
# fits; an input whose voxels cannot fit refused before reading, and
# settings whose mesh cannot fit refused before refining, each with one
# sentence naming the input and the memory needed, exit 1, nothing
# written; headers declaring huge dimensions (a TIFF page, a TIFF tile, a
# compressed MetaImage and NRRD volume, whose sizes no file size bounds)
# refused from the header alone, also where a real allocation could not
# even be tried (a 4 GB address-space limit); bad --max-memory values exit 2.
set -u
bin=${COG_BIN:?COG_BIN must point at the build folder}
dir=${COG_SCRATCH:-$(mktemp -d)}
rm -rf "$dir" && mkdir -p "$dir/in"
fails=0
passes=0
ok() { passes=$((passes + 1)); }
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }

"$bin/cogmesh-synth" sphere --size 40 -o "$dir/in/small.tif" >/dev/null || bad "synth small sphere"
"$bin/cogmesh-synth" sphere --size 200,200,100 -o "$dir/in/wide.tif" >/dev/null || bad "synth wide sphere"

# An address-space limit under which any real attempt to allocate a huge
# header's voxels fails; AddressSanitizer reserves terabytes for its shadow
# memory, so its builds run without it.
limit="ulimit -v 4000000;"
ldd "$bin/cogmesh" 2>/dev/null | grep -q libasan && limit=""

# refused CODE PATTERN OUTPUT ARGS...: exit CODE, one line on stderr
# matching PATTERN (grep -E), nothing on stdout, OUTPUT and its stats not
# written.
refused() {
  local code=$1 pat=$2 out=$3
  shift 3
  local rc
  "$@" > "$dir/r.out" 2> "$dir/r.err"
  rc=$?
  [ "$rc" = "$code" ] || { bad "$* exited $rc, expected $code: $(cat "$dir/r.err")"; return; }
  [ "$(wc -l < "$dir/r.err")" = 1 ] || { bad "$*: expected one line on stderr: $(cat "$dir/r.err")"; return; }
  grep -Eq "$pat" "$dir/r.err" || { bad "$*: '$(cat "$dir/r.err")' does not match '$pat'"; return; }
  [ ! -s "$dir/r.out" ] || { bad "$*: wrote to stdout: $(cat "$dir/r.out")"; return; }
  [ ! -e "$out" ] && [ ! -e "$out.json" ] || { bad "$*: left $out"; return; }
  ok
}

# Within the budget: meshed, and the estimate the budget was checked
# against is in the statistics.
"$bin/cogmesh" "$dir/in/small.tif" -o "$dir/small.vtu" --max-memory 300M --stats "$dir/small.json" -q \
  && [ -s "$dir/small.vtu" ] && ok || bad "a small sphere under --max-memory 300M failed"
est=$(sed -n 's/.*"estimate": {"nodes": \([0-9]*\), "bytes": \([0-9]*\)}.*/\1 \2/p' "$dir/small.json")
read -r enodes ebytes <<< "$est"
[ -n "$enodes" ] && [ "$enodes" -gt 0 ] && [ "$ebytes" -gt 0 ] && [ "$ebytes" -lt 314572800 ] && ok \
  || bad "stats estimate '$est'"

# The voxels alone do not fit: refused before reading, the sentence names
# the input, its size and type, the memory needed and the budget.
refused 1 "^cogmesh: $dir/in/wide.tif: 200 x 200 x 100 uint8 voxels need 4\.[0-9] MB to read and mesh .*, more than the memory budget of 2\.1 MB$" \
  "$dir/wide.vtu" "$bin/cogmesh" "$dir/in/wide.tif" -o "$dir/wide.vtu" --max-memory 2M --stats "$dir/wide.vtu.json"
refused 1 "^cogmesh: $dir/in/wide.tif: 200 x 200 x 100 uint8 voxels need .*more than the memory budget of 1\.0 MB$" \
  "$dir/info.json" "$bin/cogmesh" info "$dir/in/wide.tif" --max-memory 1M
# The voxels fit, the mesh the settings ask for does not: refused before
# refining (a maximal edge length of a tenth of a voxel: millions of nodes).
refused 1 "^cogmesh: $dir/in/small.tif: mesher: these sizes would make about [0-9.]+ (million|billion) nodes and .* tetrahedra needing about [0-9.]+ (GB|TB), more than the memory budget of 67 MB \(choose a larger size or interface size\)$" \
  "$dir/tiny.vtu" "$bin/cogmesh" "$dir/in/small.tif" -o "$dir/tiny.vtu" --size 0.1 --max-memory 64M
# Without --max-memory the machine's available memory is the budget: an
# absurd request is refused all the same, not left to the system's
# out-of-memory killer.
refused 1 "^cogmesh: $dir/in/small.tif: mesher: these sizes would make about [0-9.]+ (billion|trillion) nodes .*more than the memory budget of" \
  "$dir/absurd.vtu" "$bin/cogmesh" "$dir/in/small.tif" -o "$dir/absurd.vtu" --size 0.005
# In a batch, the refused input is reported and the others convert.
"$bin/cogmesh" -o "$dir/batch/" "$dir/in/small.tif" "$dir/in/wide.tif" --max-memory 4M -q 2> "$dir/batch.err"
rc=$?
[ "$rc" = 1 ] && [ -s "$dir/batch/small.vtu" ] && [ ! -e "$dir/batch/wide.vtu" ] && ok \
  || bad "batch under --max-memory 4M: exit $rc, $(ls "$dir/batch" 2>&1)"
grep -q "^cogmesh: $dir/in/wide.tif: 200 x 200 x 100 uint8 voxels need" "$dir/batch.err" && ok \
  || bad "batch: no sentence on the refused input: $(cat "$dir/batch.err")"

# Headers declaring huge dimensions. A TIFF page of 2^20 x 2^20 pixels
# (1.1 TB of uint8), with one tiny strip: libtiff reads the header alone.
# Its compression is Zstandard, whose expansion has no bound: with
# deflate (at most 1032:1) the strip would be too short for the page and
# the file refused as truncated before its size is weighed.
python3 - "$dir/in/huge.tif" <<'PY'
import struct, sys, zlib
w = h = 1 << 20
data = zlib.compress(b"\0" * 64)
tags = [(256, 4, 1, w), (257, 4, 1, h), (258, 3, 1, 8), (259, 3, 1, 50000), (262, 3, 1, 1),
        (273, 4, 1, 0), (277, 3, 1, 1), (278, 4, 1, h), (279, 4, 1, len(data))]
ifd_at = 8 + len(data)
out = bytearray(b"II*\0" + struct.pack("<I", ifd_at) + data)
out += struct.pack("<H", len(tags))
for tag, typ, count, value in tags:
    if tag == 273:
        value = 8
    if typ == 3:
        out += struct.pack("<HHIHH", tag, typ, count, value, 0)
    else:
        out += struct.pack("<HHII", tag, typ, count, value)
out += struct.pack("<I", 0)
open(sys.argv[1], "wb").write(out)
PY
# A 32 x 32 page in one tile declared 65536 x 65536 (a 4 GB tile buffer).
python3 - "$dir/in/bigtile.tif" <<'PY'
import struct, sys, zlib
data = zlib.compress(b"\0" * 64)
tags = [(256, 4, 1, 32), (257, 4, 1, 32), (258, 3, 1, 8), (259, 3, 1, 8), (262, 3, 1, 1),
        (277, 3, 1, 1), (322, 4, 1, 65536), (323, 4, 1, 65536), (324, 4, 1, 8), (325, 4, 1, len(data))]
out = bytearray(b"II*\0" + struct.pack("<I", 8 + len(data)) + data)
out += struct.pack("<H", len(tags))
for tag, typ, count, value in tags:
    out += struct.pack("<HHIHH", tag, typ, count, value, 0) if typ == 3 else struct.pack("<HHII", tag, typ, count, value)
out += struct.pack("<I", 0)
open(sys.argv[1], "wb").write(out)
PY
refused 1 "^cogmesh: $dir/in/bigtile.tif: .*tile.* 4\.3 GB, more than the memory budget of 1\.1 GB" "$dir/bigtile.msh" \
  bash -c "$limit"' exec "$@"' sh "$bin/cogmesh" "$dir/in/bigtile.tif" -o "$dir/bigtile.msh" --max-memory 1G
# A gzip-compressed MetaImage and NRRD volume of 40000^3 (64 TB): their
# file sizes say nothing about the samples.
printf 'tiny' | gzip > "$dir/in/payload.gz"
{ printf 'ObjectType = Image\nNDims = 3\nDimSize = 40000 40000 40000\nElementType = MET_UCHAR\n'
  printf 'CompressedData = True\nElementDataFile = LOCAL\n'; cat "$dir/in/payload.gz"; } > "$dir/in/huge.mha"
{ printf 'NRRD0004\ntype: uint16\ndimension: 3\nsizes: 40000 40000 40000\nencoding: gzip\n\n'
  cat "$dir/in/payload.gz"; } > "$dir/in/huge.nrrd"
for f in huge.tif huge.mha huge.nrrd; do
  case $f in
    huge.tif) pat="1048576 x 1048576 x 1 uint8 voxels need 1\.[0-9] TB to read and mesh" ;;
    huge.mha) pat="40000 x 40000 x 40000 uint8 voxels need [0-9]+ TB to read and mesh" ;;
    huge.nrrd) pat="40000 x 40000 x 40000 uint16 voxels need [0-9]+ TB to read and mesh" ;;
  esac
  refused 1 "^cogmesh: $dir/in/$f: $pat .*more than the memory budget of" "$dir/$f.vtu" \
    "$bin/cogmesh" "$dir/in/$f" -o "$dir/$f.vtu"
  # Under a 4 GB address-space limit an attempt to allocate would fail
  # with another message: the same sentence shows that none was made.
  refused 1 "^cogmesh: $dir/in/$f: $pat .*more than the memory budget of 2\.1 GB" "$dir/$f.msh" \
    bash -c "$limit"' exec "$@"' sh "$bin/cogmesh" "$dir/in/$f" -o "$dir/$f.msh" --max-memory 2G
done

# Bad values: exit 2, one sentence naming the option.
for v in 0 -5 abc 12Q 1e400 ""; do
  refused 2 "^cogmesh: --max-memory: expected a memory size such as 24G, 500M or 2048 \(megabytes\), found \"$v\"$" \
    "$dir/bad.vtu" "$bin/cogmesh" "$dir/in/small.tif" -o "$dir/bad.vtu" --max-memory "$v"
done
# Units: 1G is 1024 megabytes, both spellings.
"$bin/cogmesh" "$dir/in/small.tif" -o "$dir/g.vtu" --max-memory 1GiB -q && [ -s "$dir/g.vtu" ] && ok \
  || bad "--max-memory 1GiB refused a small sphere"

echo "cli_memory: $passes passed, $fails failed"
[ "$fails" = 0 ]
