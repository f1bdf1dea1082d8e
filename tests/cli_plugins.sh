#!/usr/bin/env bash
# OpenImageIO and VTK as plugins: cogmesh links neither; a TIFF stack meshed
# to .msh loads neither plugin (by cogmesh's own account in --stats and by
# the dynamic loader's, LD_DEBUG); the formats that need a plugin load that
# one and work; a missing or broken plugin gives one sentence naming the
# format, the plugin file and the loader's reason, exit 1 and no output;
# an installed tree (cmake --install) finds its plugins, also once moved.
set -u
bin=${COG_BIN:?COG_BIN must point at the build folder}
dir=${COG_SCRATCH:-$(mktemp -d)}
cmake=${COG_CMAKE:-cmake}
rm -rf "$dir" && mkdir -p "$dir/in" "$dir/out" "$dir/empty"
fails=0
passes=0
ok() { passes=$((passes + 1)); }
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }

"$bin/cogmesh-synth" sphere --size 24 -o "$dir/in/sphere.tif" >/dev/null || bad "synth sphere"
"$bin/cogmesh-synth" sphere --size 24 -o "$dir/in/sphere.nii" >/dev/null || bad "synth sphere.nii"
"$bin/cogmesh-synth" profile --size 40,20,1 -o "$dir/in/profile.png" >/dev/null || bad "synth profile"
pal="$dir/in/profile.png.palette"

# The executables do not depend on OpenImageIO or VTK, not even indirectly.
for x in cogmesh cogmesh-synth; do
  deps=$(ldd "$bin/$x") || bad "ldd $x failed"
  if printf '%s\n' "$deps" | grep -qiE 'OpenImageIO|libvtk'; then
    bad "$x links OpenImageIO or VTK: $(printf '%s\n' "$deps" | grep -iE 'OpenImageIO|libvtk' | head -2)"
  else
    ok
  fi
done

# Libraries the dynamic loader opened during one run of cogmesh ARGS...
# (LD_DEBUG=files), one file name a line.
loaded() {
  rm -f "$dir/ld".*
  LD_DEBUG=files LD_DEBUG_OUTPUT="$dir/ld" "$bin/cogmesh" "$@" >/dev/null 2>&1
  local rc=$?
  cat "$dir/ld".* 2>/dev/null | sed -n 's/.*file=\([^ ]*\) .*/\1/p' | sort -u
  return $rc
}
# The "plugins" list of a --stats file, "missing" without one.
plugins_of() { grep -q '^  "plugins": \[.*\],$' "$1" && sed -n 's/^  "plugins": \[\(.*\)\],$/\1/p' "$1" || echo missing; }

# --help and a TIFF stack to .msh: neither plugin, nor their libraries.
libs=$(loaded --help) || bad "--help failed"
[ -n "$libs" ] && ok || bad "LD_DEBUG showed no library at all: the check below would prove nothing"
printf '%s\n' "$libs" | grep -qiE 'cogmesh_|OpenImageIO|libvtk' && bad "--help loaded: $libs" || ok
libs=$(loaded "$dir/in/sphere.tif" -o "$dir/out/sphere.msh" --stats "$dir/out/sphere.json" -q) || bad "tif -> msh failed"
[ -s "$dir/out/sphere.msh" ] && ok || bad "tif -> msh wrote nothing"
printf '%s\n' "$libs" | grep -q 'libtiff' && ok || bad "LD_DEBUG does not show libtiff: the check below would prove nothing"
printf '%s\n' "$libs" | grep -qiE 'cogmesh_|OpenImageIO|libvtk' && bad "tif -> msh loaded: $(printf '%s ' $libs)" || ok
[ "$(plugins_of "$dir/out/sphere.json")" = "" ] && ok || bad "tif -> msh stats: plugins [$(plugins_of "$dir/out/sphere.json")]"
libs=$(loaded info "$dir/in/sphere.tif") || bad "info tif failed"
printf '%s\n' "$libs" | grep -qiE 'cogmesh_|OpenImageIO|libvtk' && bad "info tif loaded a plugin" || ok

# Each format that needs a plugin loads that one, and only it.
check_run() {   # expected-plugins output args...
  local want=$1 out=$2
  shift 2
  libs=$(loaded "$@" -o "$out" --stats "$out.json" -q) || { bad "cogmesh $* -o $out failed"; return; }
  [ -s "$out" ] && ok || bad "$out not written"
  [ "$(plugins_of "$out.json")" = "$want" ] && ok || bad "$out: stats plugins [$(plugins_of "$out.json")], expected [$want]"
  local p
  for p in oiio vtk; do
    local has=0
    printf '%s\n' "$libs" | grep -q "libcogmesh_$p.so" && has=1
    case "$want" in *"\"$p\""*) [ $has = 1 ] && ok || bad "$out: libcogmesh_$p.so not loaded" ;;
                    *) [ $has = 0 ] && ok || bad "$out: libcogmesh_$p.so loaded but not needed" ;; esac
  done
}
check_run '"vtk"' "$dir/out/sphere.vtu" "$dir/in/sphere.tif"
check_run '"vtk"' "$dir/out/sphere_legacy.vtk" "$dir/in/sphere.tif"
check_run '"vtk"' "$dir/out/sphere_nii.msh" "$dir/in/sphere.nii"
check_run '"oiio"' "$dir/out/profile.msh" "$dir/in/profile.png" --palette "$pal"
check_run '"oiio", "vtk"' "$dir/out/profile.vtu" "$dir/in/profile.png" --palette "$pal"
# The same mesh; only the comment that records the world frame differs (TIFF: none, NIfTI: RAS).
nocomment() { sed '/^\$Comments$/,/^\$EndComments$/d' "$1"; }
cmp -s <(nocomment "$dir/out/sphere.msh") <(nocomment "$dir/out/sphere_nii.msh") && ok ||
  bad "the NIfTI copy of the sphere meshed differently"
grep -q '^cogmesh .*: world frame RAS (NIfTI' "$dir/out/sphere_nii.msh" && ok || bad "the NIfTI mesh does not say it is in RAS"

# A missing plugin: exit 1, one sentence naming the format, the plugin file
# tried and dlerror(), and nothing written.
snapshot=$(cd "$dir" && find . | sort | md5sum)
expect_fail() {   # plugin-dir fragment... -- args...
  local pdir=$1
  shift
  local frags=()
  while [ "$1" != "--" ]; do frags+=("$1"); shift; done
  shift
  local err rc
  err=$(COGMESH_PLUGIN_DIR=$pdir "$bin/cogmesh" "$@" 2>&1 >/dev/null)
  rc=$?
  if [ "$rc" != 1 ]; then bad "cogmesh $* exited $rc, expected 1 ($err)"; return; fi
  if [ "$(printf '%s\n' "$err" | wc -l)" != 1 ]; then bad "cogmesh $*: expected one line, found: $err"; return; fi
  local f
  for f in "${frags[@]}"; do
    case "$err" in *"$f"*) ok ;; *) bad "cogmesh $*: message '$err' lacks '$f'" ;; esac
  done
}
none=": cannot open shared object file: No such file or directory"
expect_fail "$dir/empty" "profile.png: reading PNG images needs the OpenImageIO plugin" \
  "could not be loaded from $dir/empty/libcogmesh_oiio.so$none" -- "$dir/in/profile.png" --palette "$pal" -o "$dir/x.msh"
expect_fail "$dir/empty" "x.vtu: writing VTK XML (.vtu) meshes needs the VTK plugin" \
  "could not be loaded from $dir/empty/libcogmesh_vtk.so$none" -- "$dir/in/sphere.tif" -o "$dir/x.vtu"
expect_fail "$dir/empty" "x.vtk: writing legacy VTK (.vtk) meshes needs the VTK plugin" \
  -- "$dir/in/sphere.tif" -o "$dir/x.vtk"
expect_fail "$dir/empty" "sphere.nii: reading NIfTI volumes needs the VTK plugin" \
  "could not be loaded from $dir/empty/libcogmesh_vtk.so$none" -- "$dir/in/sphere.nii" -o "$dir/x.msh"
expect_fail "$dir/empty" "profile.png: reading PNG images needs the OpenImageIO plugin" \
  -- info "$dir/in/profile.png" --palette "$pal"
# The output's plugin is loaded before anything is read: the same message
# for an input that does not exist.
expect_fail "$dir/empty" "x.vtu: writing VTK XML (.vtu) meshes needs the VTK plugin" -- "$dir/in/none.tif" -o "$dir/x.vtu"
# A batch: every input reported, the summary exits 1.
err=$(COGMESH_PLUGIN_DIR=$dir/empty "$bin/cogmesh" -o "$dir/batch/" "$dir/in/sphere.tif" "$dir/in/profile.png" \
  --palette "$pal" 2>&1)
rc=$?
[ "$rc" = 1 ] && ok || bad "batch with a missing plugin exited $rc"
[ "$(printf '%s\n' "$err" | grep -c 'needs the VTK plugin')" -ge 2 ] && ok || bad "batch: $err"
[ -z "$(ls -A "$dir/batch")" ] && ok || bad "batch with a missing plugin wrote $(ls "$dir/batch")"
rmdir "$dir/batch"
# A file that is not a shared library, and another plugin under the name.
mkdir -p "$dir/broken" "$dir/swapped"
printf 'not a library\n' > "$dir/broken/libcogmesh_vtk.so"
cp "$bin/libcogmesh_oiio.so" "$dir/swapped/libcogmesh_vtk.so"
# What dlerror() says of such a file, asked of the same loader.
why=$(python3 -c 'import ctypes, sys
try:
    ctypes.CDLL(sys.argv[1])
except OSError as e:
    print(str(e).split(": ", 1)[1])' "$dir/broken/libcogmesh_vtk.so" 2>/dev/null)
[ -n "$why" ] || bad "python3 could not tell what dlerror() says of a broken file"
expect_fail "$dir/broken" "x.vtu: writing VTK XML (.vtu) meshes needs the VTK plugin" \
  "could not be loaded from $dir/broken/libcogmesh_vtk.so: $why" -- "$dir/in/sphere.tif" -o "$dir/x.vtu"
expect_fail "$dir/swapped" "could not be loaded from $dir/swapped/libcogmesh_vtk.so: it is not a cogmesh VTK plugin" \
  -- "$dir/in/sphere.tif" -o "$dir/x.vtu"
rm -rf "$dir/broken" "$dir/swapped"
[ "$(cd "$dir" && find . | sort | md5sum)" = "$snapshot" ] && ok || bad "a failing run left files behind"

# An installed tree, at a prefix other than the configured one: the plugins
# are found relative to the executable, also after the tree is moved.
if "$cmake" --install "$bin" --prefix "$dir/prefix" >/dev/null; then
  ok
  [ -x "$dir/prefix/bin/cogmesh" ] && ok || bad "install: no bin/cogmesh"
  vtkso=$(find "$dir/prefix" -name libcogmesh_vtk.so)
  [ -n "$vtkso" ] && [ -n "$(find "$dir/prefix" -name libcogmesh_oiio.so)" ] && ok || bad "install: plugins missing"
  [ -n "$(find "$dir/prefix/share/man/man1" -name cogmesh.1)" ] && ok || bad "install: no man page"
  mv "$dir/prefix" "$dir/moved"
  inst="$dir/moved/bin/cogmesh"
  "$inst" "$dir/in/profile.png" --palette "$pal" -o "$dir/inst.vtu" -q --stats "$dir/inst.json" && ok \
    || bad "the installed cogmesh failed on PNG -> vtu"
  [ "$(plugins_of "$dir/inst.json")" = '"oiio", "vtk"' ] && ok || bad "installed: plugins [$(plugins_of "$dir/inst.json")]"
  cmp -s "$dir/inst.vtu" "$dir/out/profile.vtu" && ok || bad "the installed cogmesh wrote another mesh"
  libdir=$dir/moved${vtkso#"$dir/prefix"}
  rm -f "$libdir"
  libdir=${libdir%/*}
  err=$("$inst" "$dir/in/sphere.tif" -o "$dir/x.vtu" 2>&1)
  case "$err" in *"needs the VTK plugin, which could not be loaded from "*"$none"*"$libdir"*) ok ;;
                 *) bad "installed, plugin removed: the message does not name $libdir: $err" ;; esac
  [ ! -e "$dir/x.vtu" ] && ok || bad "installed, plugin removed: wrote x.vtu"
  rm -rf "$dir/moved" "$dir/inst.vtu" "$dir/inst.json"
else
  bad "cmake --install $bin failed"
fi

echo "$passes passed, $fails failed"
[ "$fails" = 0 ]
